"""Pictures and videos of the CALVIN-like tabletop for the docs (docs/robot/).

Writes ``scene.png`` (static camera, and the gripper camera beside it) and, for each VideoWorld
task group (Push, Open/Close, Turn on/off), one scripted-expert rollout as ``<group>.mp4``
(OpenCV ``mp4v``; H.264 is not available here) plus a ``<group>.png`` filmstrip for Markdown.
Usage::

    python -m data_recipes.robot_media --out docs/robot --size 128
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

GROUP_TASKS = {
    "push": "push_red_block_right",
    "open_close": "open_drawer",
    "turn_on_off": "turn_on_lightbulb",
}


def _write_png(path: Path, rgb: np.ndarray) -> None:
    import cv2

    if not cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)):
        raise OSError(f"could not write {path}: check that the folder is writable")


def write_mp4(path: Path, frames: list[np.ndarray], fps: int = 30) -> None:
    """Write RGB frames as an ``mp4v`` MP4 (H.264 is not available in this OpenCV)."""
    import cv2

    h, w, _ = frames[0].shape
    out = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    if not out.isOpened():
        raise OSError(f"OpenCV cannot open {path} for writing with fourcc mp4v")
    for f in frames:
        out.write(cv2.cvtColor(f, cv2.COLOR_RGB2BGR))
    out.release()


def scene_picture(size: int = 256, seed: int = 0) -> np.ndarray:
    """Static camera at ``size`` px next to the gripper camera, lights on, drawer half open."""
    from videoworld.envs.tabletop import TabletopEnv

    env = TabletopEnv(
        task="turn_off_led", image_size=size, cameras=("static", "gripper"), gripper_image_size=size
    )
    env.reset(seed=seed)
    env.scene.set_joint("drawer", 0.12)
    env.scene.set_joint("switch", 0.08)
    env.scene.step_physics(4)
    img = np.concatenate([env.scene.render_static(size), env.scene.render_gripper(size)], axis=1)
    env.close()
    return img


def rollout(task: str, size: int = 128, seed: int = 0) -> tuple[list[np.ndarray], dict]:
    """Frames of one expert episode of ``task`` (static camera) and its result."""
    from videoworld.envs.expert import run_expert_episode
    from videoworld.envs.tabletop import TabletopEnv

    env = TabletopEnv(task=task, image_size=size)
    frames: list[np.ndarray] = []
    result = run_expert_episode(
        env,
        seed,
        on_reset=lambda o, i: frames.append(o["rgb_static"]),
        on_step=lambda o, a, i: frames.append(o["rgb_static"]),
    )
    for _ in range(15):  # hold the last frame for half a second
        frames.append(frames[-1])
    env.close()
    return frames, result


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="robot-media", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="docs/robot", help="output folder")
    ap.add_argument("--size", type=int, default=128, help="video frame side in pixels")
    ap.add_argument("--scene-size", type=int, default=256, help="scene picture side in pixels")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    _write_png(out / "scene.png", scene_picture(args.scene_size, args.seed))
    print(f"wrote {out / 'scene.png'}")
    for group, task in GROUP_TASKS.items():
        frames, result = rollout(task, args.size, args.seed)
        write_mp4(out / f"{group}.mp4", frames)
        pick = np.linspace(0, len(frames) - 16, 6).astype(int)
        _write_png(out / f"{group}.png", np.concatenate([frames[i] for i in pick], axis=1))
        print(
            f"wrote {out / f'{group}.mp4'}: {task} '{result['instruction']}', "
            f"success={result['success']} in {result['steps']} steps"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
