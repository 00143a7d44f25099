"""Robot video recipe: scripted-expert episodes of the CALVIN-like tabletop -> WebDataset shards.

VideoWorld (Ren et al., CVPR 2025, Sec. 4.3) learns CALVIN's Push, Open/Close and Turn on/off
tasks from video. We cannot download CALVIN, so this recipe records our scripted expert
(:mod:`videoworld.envs.expert`) in our PyBullet rebuild of the scene and writes two datasets
(see "Robot data" in docs/ARCHITECTURE.md):

- ``<out>/frames/<split>/``: one sample per clip, key ``e{episode:06d}_t{step:04d}``;
  ``frames.png`` holds the 1+H frames ``step, step+s, ..., step+H*s`` (s = frame stride) tiled
  horizontally, ``meta.json`` the clip's H*s relative actions (CALVIN scaling; executed, and
  the expert's own as ``expert_actions``: they differ only under ``--perturb``), robot_obs and
  scene_obs of its frames, instruction, task, success, episode and step.
- ``<out>/episodes/<split>/``: one sample per episode, key ``e{episode:06d}``; ``frames.png``
  (all T+1 frames tiled), ``actions.npy`` [T, 7], ``expert_actions.npy`` [T, 7],
  ``robot_obs.npy`` [T+1, 15], ``scene_obs.npy``
  [T+1, 24], ``meta.json`` (task, instruction, success, ...): full histories for closed-loop work.

Shard ``i`` of a split holds episodes ``i*E .. i*E+E-1`` (E = --episodes-per-shard); workers write
shards with ``write_shard`` and the main process records them, so a killed run resumes where it
stopped. Each shard starts from a new simulation (:func:`fresh_env`): PyBullet's
``restoreState`` does not undo all an earlier episode left, and which shards a worker ran
before depends on the pool's scheduling, so a shard's bytes now depend only on its episodes.
Episode ``e`` does task ``tasks[e % len(tasks)]`` (val ids start at 500000).
Usage::

    python -m data_recipes.robot_demos --out data/robot --train-episodes 1152 --val-episodes 48
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import asdict, dataclass, field
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from data_recipes.robot_samples import clip_samples, episode_sample
from videoworld.envs.expert import MOTIONS

RECIPE = "robot_demos"
RECIPE_VERSION = "1"
VAL_EPISODE_OFFSET = 500_000


@dataclass
class RobotDemosConfig:
    """Parameters of the robot recipe (they are stored in the manifests).

    Attributes:
        out: dataset root (frames/ and episodes/ are created below it).
        train_episodes: expert episodes in the train split.
        val_episodes: expert episodes in the val split.
        episodes_per_shard: episodes per shard (the unit of parallel, resumable work).
        image_size: static camera image side in pixels (CALVIN: 200; CPU default 64).
        gripper_camera: also record the gripper camera (``frames_gripper.png``).
        gripper_image_size: gripper camera image side (CALVIN: 84).
        H: frames after the first one in a clip (release CALVIN config: 9).
        frame_stride: control steps between consecutive clip frames.
        clip_every: control steps between the starts of consecutive clips of an episode.
        seed: base seed; episode e is reset with seed * 1_000_003 + e.
        tasks: task names (default: all 12).
        keep_failures: keep episodes in which the expert failed (flagged success=false).
        val_instructions: phrasings used in the val split ("train" or "heldout").
        max_steps: episode limit (CALVIN: 360).
        give_up: stop an episode this many steps after the expert's plan ended without success.
        perturb: per-step probability that a DART-style push of the executed action starts
            (:class:`videoworld.envs.expert.Perturbation`; 0 = clean demonstrations). The
            expert's own actions are kept beside the executed ones as ``expert_actions``.
        motion: how the expert moves to each waypoint (:class:`videoworld.envs.expert.
            ScriptedExpert`): "sync" (translation and rotation arrive together) or "sequential".
        workers: worker processes.
    """

    out: str = field(
        default_factory=lambda: os.path.join(os.environ.get("VW_DATA", "data"), "robot")
    )
    train_episodes: int = 1152
    val_episodes: int = 48
    episodes_per_shard: int = 8
    image_size: int = 64
    gripper_camera: bool = False
    gripper_image_size: int = 84
    H: int = 9
    frame_stride: int = 1
    clip_every: int = 3
    seed: int = 0
    tasks: tuple[str, ...] = ()
    keep_failures: bool = False
    val_instructions: str = "train"
    max_steps: int = 360
    give_up: int = 30
    perturb: float = 0.0
    motion: str = "sequential"
    workers: int = 2

    def params(self) -> dict:
        """The fields that define the data (a resumed run must use the same ones)."""
        d = asdict(self)
        for k in ("out", "workers", "train_episodes", "val_episodes"):
            d.pop(k)
        d["tasks"] = list(d["tasks"])
        if d["perturb"] == 0.0:  # clean data: the manifests of before the option still match
            d.pop("perturb")
        if d["motion"] == "sequential":  # the expert of before the option: its manifests match
            d.pop("motion")
        return d


_ENV = {}


def _env(cfg: RobotDemosConfig):
    from videoworld.envs.tabletop import TabletopEnv

    key = (cfg.image_size, cfg.gripper_camera, cfg.gripper_image_size, cfg.max_steps)
    if key not in _ENV:
        cams = ("static", "gripper") if cfg.gripper_camera else ("static",)
        _ENV[key] = TabletopEnv(
            image_size=cfg.image_size,
            cameras=cams,
            gripper_image_size=cfg.gripper_image_size,
            max_episode_steps=cfg.max_steps,
        )
    return _ENV[key]


def fresh_env() -> None:
    """Close this process's cached simulations: the next episode builds a new one."""
    while _ENV:
        _ENV.popitem()[1].close()


def record_episode(cfg: RobotDemosConfig, episode: int, split: str) -> dict:
    """Roll out the expert for ``episode`` and return its frames, actions and states."""
    from videoworld.envs.expert import run_expert_episode
    from videoworld.envs.tasks import TASK_NAMES

    tasks = list(cfg.tasks) or list(TASK_NAMES)
    local = episode - (VAL_EPISODE_OFFSET if split == "val" else 0)
    task = tasks[local % len(tasks)]
    env = _env(cfg)
    env.instruction_split = cfg.val_instructions if split == "val" else "train"
    seed = cfg.seed * 1_000_003 + episode
    rec = {
        k: [] for k in ("static", "gripper", "actions", "expert_actions", "robot_obs", "scene_obs")
    }

    def keep(obs, action=None, info=None):
        rec["static"].append(obs["rgb_static"])
        if cfg.gripper_camera:
            rec["gripper"].append(obs["rgb_gripper"])
        rec["robot_obs"].append(obs["robot_obs"])
        rec["scene_obs"].append(obs["scene_obs"])
        if action is not None:
            rec["actions"].append(action)
            rec["expert_actions"].append(info["expert_action"])

    result = run_expert_episode(
        env,
        seed,
        options={"task": task},
        on_reset=lambda o, i: keep(o),
        on_step=keep,
        give_up=cfg.give_up,
        perturb=cfg.perturb,
        motion=cfg.motion,
    )
    return {
        "episode": episode,
        "seed": seed,
        "split": split,
        "task": task,
        "instruction": result["instruction"],
        "instruction_split": env.instruction_split,
        "success": result["success"],
        "num_steps": result["steps"],
        "static": np.stack(rec["static"]),
        "gripper": np.stack(rec["gripper"]) if rec["gripper"] else None,
        "actions": np.stack(rec["actions"]).astype(np.float32),
        "expert_actions": np.stack(rec["expert_actions"]).astype(np.float32),
        "robot_obs": np.stack(rec["robot_obs"]).astype(np.float32),
        "scene_obs": np.stack(rec["scene_obs"]).astype(np.float32),
    }


def write_unit(job: tuple[RobotDemosConfig, str, int, list[int]]) -> dict:
    """Worker: record the episodes of shard ``index`` of ``split`` and write both shards."""
    from videoworld.data.shards import write_shard

    cfg, split, index, episodes = job
    t0 = time.time()
    fresh_env()  # the shard's episodes then depend on nothing this worker ran before
    eps = [record_episode(cfg, e, split) for e in episodes]
    frames = sum(e["num_steps"] + 1 for e in eps)
    kept = [e for e in eps if e["success"] or cfg.keep_failures]
    root = Path(cfg.out)
    n_clips = write_shard(
        root / "frames" / split,
        index,
        (c for e in kept for c in clip_samples(e, cfg.H, cfg.frame_stride, cfg.clip_every)),
    )
    n_eps = write_shard(root / "episodes" / split, index, (episode_sample(e) for e in kept))
    return {
        "split": split,
        "index": index,
        "clips": n_clips,
        "episodes": n_eps,
        "frames": frames,
        "successes": sum(e["success"] for e in eps),
        "attempts": len(eps),
        "seconds": time.time() - t0,
    }


def _check_params(split_dir: Path, params: dict) -> None:
    import json

    manifest = split_dir / "manifest.json"
    if manifest.is_file():
        old = json.loads(manifest.read_text()).get("params")
        if old is not None and old != params:
            diff = {k: (old.get(k), v) for k, v in params.items() if old.get(k) != v}
            raise SystemExit(
                f"{split_dir} was made with other parameters {diff} (old, new): "
                f"delete it or rerun with the same arguments"
            )


def generate(cfg: RobotDemosConfig, progress: bool = True) -> dict:
    """Write (or complete) the train and val splits of both datasets; returns a summary."""
    from tqdm import tqdm

    from videoworld.data.shards import ShardSetWriter
    from videoworld.envs.tasks import TASK_NAMES

    bad = [t for t in cfg.tasks if t not in TASK_NAMES]
    if bad:
        raise ValueError(f"unknown tasks {bad}: choose from {', '.join(TASK_NAMES)}")
    root, params = Path(cfg.out), cfg.params()
    writers, jobs = {}, []
    for split, count, offset in (
        ("train", cfg.train_episodes, 0),
        ("val", cfg.val_episodes, VAL_EPISODE_OFFSET),
    ):
        for kind in ("frames", "episodes"):
            _check_params(root / kind / split, params)
            writers[kind, split] = ShardSetWriter(root / kind / split, RECIPE, RECIPE_VERSION)
        for index, start in enumerate(range(0, count, cfg.episodes_per_shard)):
            if all(writers[k, split].done(index) for k in ("frames", "episodes")):
                continue
            eps = list(range(offset + start, offset + min(start + cfg.episodes_per_shard, count)))
            jobs.append((cfg, split, index, eps))
    t0, frames, attempts, successes = time.time(), 0, 0, 0
    bar = tqdm(total=len(jobs), desc="robot demos (shards)", disable=not progress)
    ctx = get_context("spawn")
    pool = ctx.Pool(cfg.workers) if cfg.workers > 1 and len(jobs) > 1 else None
    try:
        results = pool.imap_unordered(write_unit, jobs) if pool else map(write_unit, jobs)
        for r in results:
            writers["frames", r["split"]].record(r["index"], r["clips"])
            writers["episodes", r["split"]].record(r["index"], r["episodes"])
            frames, attempts, successes = (
                frames + r["frames"],
                attempts + r["attempts"],
                successes + r["successes"],
            )
            bar.update(1)
            bar.set_postfix(
                fps=f"{frames / max(time.time() - t0, 1e-9):.0f}", success=f"{successes}/{attempts}"
            )
    finally:
        bar.close()
        if pool:
            pool.close()
            pool.join()
    s, gs = cfg.image_size, cfg.gripper_image_size
    common = dict(
        source="videoworld.envs scripted expert in the CALVIN-like PyBullet tabletop",
        params=params,
        H=cfg.H,
        image_size=s,
        frame_stride=cfg.frame_stride,
    )
    for split in ("train", "val"):
        clip_shapes = {"frames.png": [s, (1 + cfg.H) * s, 3]}
        ep_shapes = {
            "frames.png": [s, "(T+1)*S", 3],
            "actions.npy": ["T", 7],
            "expert_actions.npy": ["T", 7],
            "robot_obs.npy": ["T+1", 15],
            "scene_obs.npy": ["T+1", 24],
        }
        if cfg.gripper_camera:
            clip_shapes["frames_gripper.png"] = [gs, (1 + cfg.H) * gs, 3]
            ep_shapes["frames_gripper.png"] = [gs, "(T+1)*S", 3]
        writers["frames", split].finish(
            **common, shapes=clip_shapes, dtypes={"frames.png": "uint8"}
        )
        writers["episodes", split].finish(
            **common,
            shapes=ep_shapes,
            dtypes={
                "frames.png": "uint8",
                "actions.npy": "float32",
                "expert_actions.npy": "float32",
                "robot_obs.npy": "float32",
                "scene_obs.npy": "float32",
            },
        )
    elapsed = time.time() - t0
    return {
        "shards_written": len(jobs),
        "frames": frames,
        "seconds": elapsed,
        "frames_per_s": frames / max(elapsed, 1e-9),
        "successes": successes,
        "attempts": attempts,
    }


def _field_help(name: str) -> str:
    """The attribute's line of the :class:`RobotDemosConfig` docstring (the --help text)."""
    doc = RobotDemosConfig.__doc__ or ""
    marker = f"        {name}: "
    start = doc.find(marker)
    if start < 0:
        return name
    end = doc.find("\n        ", start + len(marker))
    text = doc[start + len(marker) : end if end > 0 else None]
    return " ".join(text.split()).rstrip(".")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="robot-demos", description=__doc__.split("\n\n")[0])
    d = RobotDemosConfig()
    ap.add_argument("--out", default=d.out, help="dataset root (default $VW_DATA/robot)")
    for name in (
        "train_episodes",
        "val_episodes",
        "episodes_per_shard",
        "image_size",
        "gripper_image_size",
        "H",
        "frame_stride",
        "clip_every",
        "seed",
        "max_steps",
        "give_up",
        "workers",
    ):
        ap.add_argument(
            f"--{name.replace('_', '-')}",
            dest=name,
            type=int,
            default=getattr(d, name),
            help=f"{_field_help(name)} (default {getattr(d, name)})",
        )
    ap.add_argument("--perturb", type=float, default=d.perturb, help=_field_help("perturb"))
    ap.add_argument("--motion", choices=MOTIONS, default=d.motion, help=_field_help("motion"))
    ap.add_argument("--gripper-camera", action="store_true", help="also record the gripper camera")
    ap.add_argument("--keep-failures", action="store_true", help="keep failed expert episodes")
    ap.add_argument("--val-instructions", choices=("train", "heldout"), default=d.val_instructions)
    ap.add_argument("--tasks", nargs="*", default=[], help="task names (default: all 12)")
    ap.add_argument(
        "--episodes-per-task",
        type=int,
        default=0,
        help="shortcut: N train and max(1, N // 6) val episodes per task (overrides the counts)",
    )
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    return ap


def main(argv: list[str] | None = None) -> int:
    args = vars(build_parser().parse_args(argv))
    quiet = args.pop("quiet")
    per_task = args.pop("episodes_per_task")
    args["tasks"] = tuple(args["tasks"])
    if per_task > 0:
        from videoworld.envs.tasks import TASK_NAMES

        n_tasks = len(args["tasks"] or TASK_NAMES)
        args["train_episodes"] = per_task * n_tasks
        args["val_episodes"] = max(1, per_task // 6) * n_tasks
    cfg = RobotDemosConfig(**args)
    for name in ("H", "frame_stride", "clip_every", "episodes_per_shard", "image_size", "workers"):
        if getattr(cfg, name) < 1:
            raise SystemExit(f"--{name.replace('_', '-')} must be >= 1, got {getattr(cfg, name)}")
    summary = generate(cfg, progress=not quiet)
    print(
        f"robot demos: {summary['shards_written']} shards written, {summary['frames']} frames in "
        f"{summary['seconds']:.0f} s ({summary['frames_per_s']:.1f} frames/s), expert success "
        f"{summary['successes']}/{summary['attempts']} -> {cfg.out}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
