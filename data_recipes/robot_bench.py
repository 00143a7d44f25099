"""Benchmark of robot data generation: render and physics cost, and recipe frames per second.

Prints (1) TinyRenderer milliseconds per static-camera frame at the given sizes, (2) milliseconds
per 30 Hz control step without rendering (IK + 8 physics steps + the task check), and (3) the
frames per second of :mod:`data_recipes.robot_demos` end to end (expert rollouts, rendering, PNG
encoding and shard writing) into a temporary folder, with 1 and with ``--workers`` processes.
Usage::

    python -m data_recipes.robot_bench --sizes 64 96 --episodes 8 --workers 2
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np


def render_ms(size: int, frames: int = 30, gripper: bool = False) -> float:
    """Milliseconds per rendered frame (static camera, plus the gripper camera if asked)."""
    from videoworld.envs.tabletop import TabletopEnv

    env = TabletopEnv(task="open_drawer", image_size=size, cameras=())
    env.reset(seed=0)
    t0 = time.perf_counter()
    for _ in range(frames):
        env.scene.render_static(size)
        if gripper:
            env.scene.render_gripper(84)
    ms = 1000 * (time.perf_counter() - t0) / frames
    env.close()
    return ms


def step_ms(steps: int = 200) -> float:
    """Milliseconds per control step without rendering (IK + 8 x 240 Hz physics + check)."""
    from videoworld.envs.tabletop import TabletopEnv

    env = TabletopEnv(task="open_drawer", cameras=())
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    for _ in range(steps):
        env.step(rng.uniform(-0.3, 0.3, 7).astype(np.float32))
    ms = 1000 * (time.perf_counter() - t0) / steps
    env.close()
    return ms


def recipe_fps(episodes: int, workers: int, image_size: int) -> dict:
    """End-to-end frames/s of the robot recipe for ``episodes`` episodes (train split only).

    With one worker the recipe runs in this process, so ``cpu_seconds`` (process CPU time) gives
    frames per CPU-second, a figure that does not depend on how busy the machine is.
    """
    from data_recipes.robot_demos import RobotDemosConfig, generate

    with tempfile.TemporaryDirectory() as tmp:
        cfg = RobotDemosConfig(
            out=tmp,
            train_episodes=episodes,
            val_episodes=0,
            episodes_per_shard=max(1, episodes // (2 * workers)),
            image_size=image_size,
            workers=workers,
        )
        cpu0 = time.process_time()
        result = generate(cfg, progress=False)
        result["cpu_seconds"] = time.process_time() - cpu0 if workers == 1 else float("nan")
        return result


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="robot-bench", description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[64, 96], help="render sizes to time")
    ap.add_argument(
        "--episodes", type=int, default=8, help="episodes for the end-to-end recipe timing"
    )
    ap.add_argument(
        "--workers", type=int, default=2, help="processes for the parallel recipe timing"
    )
    ap.add_argument("--image-size", type=int, default=64, help="render size in the recipe timing")
    args = ap.parse_args(argv)
    for s in args.sizes:
        print(
            f"render {s}x{s} static: {render_ms(s):.1f} ms/frame; with 84 px gripper camera: "
            f"{render_ms(s, gripper=True):.1f} ms/frame"
        )
    print(f"control step without rendering: {step_ms():.2f} ms")
    for w in sorted({1, args.workers}):
        r = recipe_fps(args.episodes, w, args.image_size)
        cpu = f", {r['frames'] / r['cpu_seconds']:.1f} frames per CPU-second" if w == 1 else ""
        print(
            f"recipe, {args.image_size} px, {w} worker(s): {r['frames']} frames in {r['seconds']:.1f} s = "
            f"{r['frames_per_s']:.1f} frames/s{cpu} (expert success {r['successes']}/{r['attempts']})"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
