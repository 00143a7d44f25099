"""Robot oracle diagnostic (issue 10): does the action-supervised transformer fail because it does
not generalise, or because it does not fit its own demonstrations?

1. Closed-loop success from the reset seeds of the first training episodes (layouts it trained
   on, training phrasings) against the eval stage's fresh seeds (``RobotEvalData.jobs``), the
   same number of rollouts per task, at most ``--max-steps`` steps.
2. Open loop on the recorded frames of the first training episodes: the oracle's action against
   the recorded one (MSE of the six continuous dims over the first ``--open-loop-steps`` steps).
3. With ``--approach``, instead: where the closed loop goes wrong. For each fresh eval seed the
   scripted expert plans from the reset state (not executed); its second waypoint is the contact
   point (under the block's side, between the drawer handle and face, at the switch or the
   button). Per rollout: the closest the oracle's TCP comes to that point, and the share of steps
   whose commanded target is more than 5 cm from the TCP (the arm is blocked, e.g. by the table,
   while the relative actions keep moving the target away; the env only clips it to the
   workspace).

    .venv/bin/python -m benchmarks.robot_oracle --ckpt runs/robot/ar_oracle/checkpoints/best.ckpt
    .venv/bin/python -m benchmarks.robot_oracle --approach --per-task 2

Action labels are read here, by a diagnostic of the action-supervised baseline.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch
import webdataset as wds

from data_recipes.robot_samples import untile
from videoworld.data.shards import decode_member, list_shards
from videoworld.envs.tabletop import TabletopEnv
from videoworld.envs.tasks import get_task
from videoworld.evaluate.robot_data import RobotEvalData
from videoworld.evaluate.robot_module import RobotEvalModule


def training_episodes(split_dir: Path, n: int) -> list[dict]:
    """The first ``n`` recorded episodes: ``meta`` (task, seed, instruction), frames, actions."""
    out: list[dict] = []
    for shard in list_shards(split_dir):
        for s in wds.WebDataset(str(shard), shardshuffle=False):
            out.append(
                {
                    "meta": decode_member("meta.json", s["meta.json"]),
                    "frames": untile(decode_member("frames.png", s["frames.png"])),
                    "actions": decode_member("actions.npy", s["actions.npy"]),
                    "robot_obs": decode_member("robot_obs.npy", s["robot_obs.npy"]),
                }
            )
            if len(out) == n:
                return out
    raise SystemExit(f"{split_dir} has {len(out)} episodes < {n}: run 'make data DOMAIN=robot'")


def success(module: RobotEvalModule, jobs: list[dict], batch: int) -> str:
    recs = [
        r for k in range(0, len(jobs), batch) for r in module.rollout("oracle", jobs[k : k + batch])
    ]
    groups: dict[str, list[bool]] = {}
    for r in recs:
        groups.setdefault(r["group"], []).append(r["success"])
    per = ", ".join(f"{g} {sum(v)}/{len(v)}" for g, v in sorted(groups.items()))
    return f"{sum(r['success'] for r in recs)}/{len(recs)} ({per})"


class Replay:
    """Stands in for the env of a recorded episode where an agent reads the robot state
    (``env.unwrapped.scene.robot.observation()``): the recorded ``robot_obs`` of step ``t``."""

    def __init__(self, robot_obs: np.ndarray) -> None:
        self.robot_obs, self.t = robot_obs, 0
        self.unwrapped, self.scene, self.robot = self, self, self

    def observation(self) -> np.ndarray:
        return self.robot_obs[self.t]


@torch.no_grad()
def open_loop(agent, episode: dict, steps: int) -> tuple[float, np.ndarray, np.ndarray]:
    """Feed the recorded frames (and robot states) one by one -> (continuous MSE, first
    prediction, first label)."""
    frames, acts = episode["frames"], episode["actions"]
    replay = Replay(episode["robot_obs"])
    agent.reset(frames[:1], [episode["meta"]["instruction"]], [replay], [0])
    pred = []
    for t in range(min(steps, len(acts))):
        replay.t = t
        pred.append(agent.act(frames[t][None], [0])[0])
    pred = np.stack(pred)
    err = float(((pred[:, :6] - acts[: len(pred), :6]) ** 2).mean())
    return err, pred[0, :6], acts[0, :6]


@torch.no_grad()
def approach(module: RobotEvalModule, jobs: list[dict], max_steps: int) -> list[dict]:
    """Closed-loop oracle rollouts, one job at a time: success, the TCP's closest distance to the
    expert's planned contact point, and the share of steps with the target > 5 cm off the TCP."""
    from videoworld.envs.expert import ScriptedExpert

    agent, env, out = module.agents["oracle"], module._env(0), []
    for job in jobs:
        env.instruction_split = job["instruction_split"]
        obs, info = env.reset(seed=job["seed"], options={"task": job["task"]})
        expert = ScriptedExpert(env, seed=job["seed"])
        expert.reset()
        contact = expert.plan[1].pos
        agent.reset(obs["rgb_static"][None], [info["instruction"]], [env], [job["seed"]])
        frame, closest, runaway, ok, steps = obs["rgb_static"], np.inf, 0, False, 0
        while steps < max_steps:
            steps += 1
            action = np.asarray(agent.act(frame[None], [0])[0], np.float32)
            obs, _, terminated, truncated, info = env.step(action)
            frame = obs["rgb_static"]
            tcp = np.asarray(env.unwrapped.scene.robot.tcp_pose()[0])
            closest = min(closest, float(np.linalg.norm(tcp - contact)))
            runaway += float(np.linalg.norm(env.unwrapped.target_pos - tcp)) > 0.05
            if terminated or truncated:
                ok = bool(info["success"])
                break
        out.append({**job, "success": ok, "closest_m": closest, "runaway": runaway / steps})
    return out


def print_approach(recs: list[dict]) -> None:
    by_group: dict[str, list[dict]] = {}
    for r in recs:
        by_group.setdefault(r["group"], []).append(r)
    for group, rs in sorted(by_group.items()):
        close = np.array([r["closest_m"] for r in rs])
        print(
            f"{group}: {sum(r['success'] for r in rs)}/{len(rs)} succeeded; closest approach to "
            f"the contact point: median {100 * np.median(close):.1f} cm, within 2 cm in "
            f"{int((close < 0.02).sum())}/{len(rs)}; steps with the target > 5 cm off the TCP: "
            f"{100 * np.mean([r['runaway'] for r in rs]):.0f}% (failed rollouts: "
            f"{100 * np.mean([r['runaway'] for r in rs if not r['success']] or [0]):.0f}%)"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--ckpt", type=Path, default=Path("runs/robot/ar_oracle/checkpoints/best.ckpt")
    )
    parser.add_argument(
        "--tokenizer", type=Path, default=Path("runs/robot/tokenizer/checkpoints/best.ckpt")
    )
    parser.add_argument("--data", type=Path, default=Path("data/robot"))
    parser.add_argument("--per-task", type=int, default=3, help="rollouts per task and layout kind")
    parser.add_argument("--max-steps", type=int, default=180)
    parser.add_argument("--open-loop-episodes", type=int, default=3)
    parser.add_argument("--open-loop-steps", type=int, default=40)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument(
        "--approach", action="store_true", help="only the contact-point diagnostic (3.)"
    )
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    module = RobotEvalModule(
        agents=["oracle"],
        oracle_ckpt=args.ckpt,
        tokenizer_ckpt=args.tokenizer,
        max_steps=args.max_steps,
        videos_per_group=0,
    )
    module.setup("test")
    fresh = RobotEvalData(
        data_dir=args.data, rollouts_per_task=args.per_task, instruction_splits=["train"]
    ).jobs()
    if args.approach:
        t0 = time.time()
        print_approach(approach(module, fresh, args.max_steps))
        print(f"{len(fresh)} rollouts in {time.time() - t0:.0f} s")
        return
    episodes = training_episodes(args.data / "episodes" / "train", 12 * args.per_task)
    seen = [
        {
            "task": e["meta"]["task"],
            "group": get_task(e["meta"]["task"]).group,
            "seed": e["meta"]["seed"],
            "instruction_split": "train",
            "index": i,
        }
        for i, e in enumerate(episodes)
    ]
    for name, jobs in (("training layouts", seen), ("fresh layouts", fresh)):
        t0 = time.time()
        print(f"{name}: {success(module, jobs, 12)} in {time.time() - t0:.0f} s", flush=True)
    np.set_printoptions(precision=2, suppress=True)
    env = TabletopEnv(image_size=module.image_size)
    for e in episodes[: args.open_loop_episodes]:
        obs, _ = env.reset(seed=e["meta"]["seed"], options={"task": e["meta"]["task"]})
        gap = int(np.abs(obs["rgb_static"].astype(int) - e["frames"][0].astype(int)).max())
        err, first, label = open_loop(module.agents["oracle"], e, args.open_loop_steps)
        print(
            f"open loop, episode {e['meta']['episode']} ({e['meta']['task']}): MSE {err:.4f} over "
            f"{args.open_loop_steps} steps; first action predicted {first[:3]}, recorded "
            f"{label[:3]}; env reset vs recorded frame 0: max pixel difference {gap}"
        )


if __name__ == "__main__":
    main()
