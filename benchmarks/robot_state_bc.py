"""Robot diagnostic (issue 10): is perception what holds the action-supervised oracle back?

The oracle sees the frames through 8x8 tokenizer ids and reaches 36-43% of the eval stage's
rollouts (floor: 80% per group). This benchmark trains the same kind of behaviour-cloning policy
on the simulator's privileged state instead of pixels: CALVIN's ``robot_obs`` (as features,
:func:`videoworld.envs.proprio.proprio_features`) and ``scene_obs`` (block poses, drawer, slider,
switch, button, lights) and the task as a one-hot, from every training episode's expert
actions, with the oracle's action chunking (the next ``--chunk`` actions, executed as a temporal
ensemble). It is then rolled out in the closed loop from the eval stage's seeds (layouts the
training data did not use), rendering nothing.

Compared at equal training (``--steps`` x ``--batch``; the oracle's main-job budget is 1200 x 16):
where this policy succeeds and the oracle does not, the oracle's gap is perception; where both
fail, it is in the set-up or the budget (docs/BENCHMARKS.md, robot, session 13).

    .venv/bin/python -m benchmarks.robot_state_bc --steps 1200 --batch 16
    .venv/bin/python -m benchmarks.robot_state_bc --steps 10000

Action labels and simulator state are read here, by a diagnostic baseline; no stage reads them.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch
import webdataset as wds
from torch import nn

from videoworld.ar.oracle import to_action
from videoworld.data.shards import decode_member, list_shards
from videoworld.envs.proprio import proprio_features
from videoworld.envs.tasks import TASK_NAMES
from videoworld.evaluate.robot_agent import temporal_ensemble
from videoworld.evaluate.robot_data import RobotEvalData


def load_episodes(split_dir: Path) -> list[dict]:
    """Every recorded episode of a split: task index, robot_obs, scene_obs and expert actions."""
    shards = list_shards(split_dir)
    if not shards:
        raise SystemExit(f"no episode shards in {split_dir}: run 'make data DOMAIN=robot'")
    out = []
    for shard in shards:
        for s in wds.WebDataset(str(shard), shardshuffle=False):
            meta = decode_member("meta.json", s["meta.json"])
            key = "expert_actions.npy" if "expert_actions.npy" in s else "actions.npy"
            out.append(
                {
                    "task": TASK_NAMES.index(meta["task"]),
                    "robot_obs": decode_member("robot_obs.npy", s["robot_obs.npy"]),
                    "scene_obs": decode_member("scene_obs.npy", s["scene_obs.npy"]),
                    "actions": decode_member(key, s[key]),
                }
            )
    return out


def features(robot_obs: np.ndarray, scene_obs: np.ndarray, task: int) -> torch.Tensor:
    """[T, 15], [T, 24], task -> [T, 11 + 24 + 12] policy inputs."""
    r = proprio_features(torch.as_tensor(robot_obs, dtype=torch.float32))
    s = torch.as_tensor(scene_obs, dtype=torch.float32) * 4
    t = torch.zeros(len(r), len(TASK_NAMES))
    t[:, task] = 1.0
    return torch.cat([r, s, t], -1)


def training_set(episodes: list[dict], chunk: int) -> tuple[torch.Tensor, torch.Tensor]:
    """(inputs [N, F], targets [N, chunk, 7]): each step's state and its next ``chunk`` actions.
    Past the episode's end its last action repeats (the oracle's clips instead stop H steps
    before the end, so it never trains on the last steps' states)."""
    xs, ys = [], []
    for ep in episodes:
        a = torch.as_tensor(ep["actions"], dtype=torch.float32)
        n = len(a)
        xs.append(features(ep["robot_obs"][:n], ep["scene_obs"][:n], ep["task"]))
        idx = (torch.arange(n)[:, None] + torch.arange(chunk)[None]).clamp(max=n - 1)
        ys.append(a[idx])
    return torch.cat(xs), torch.cat(ys)


class StatePolicy(nn.Module):
    """MLP: state features -> the next ``chunk`` actions (xyz, Euler deltas, gripper logit)."""

    def __init__(self, in_dim: int, chunk: int, width: int = 256, depth: int = 3) -> None:
        super().__init__()
        layers, d = [], in_dim
        for _ in range(depth):
            layers += [nn.Linear(d, width), nn.GELU()]
            d = width
        self.net = nn.Sequential(*layers, nn.Linear(d, chunk * 7))
        self.chunk = chunk

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x).view(len(x), self.chunk, 7)


def loss_fn(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """MSE on the six continuous dims plus a small BCE on the gripper (as the oracle's head)."""
    mse = (pred[..., :6] - target[..., :6]).pow(2).mean()
    grip = nn.functional.binary_cross_entropy_with_logits(
        pred[..., 6], (target[..., 6] > 0).float()
    )
    return mse + 0.1 * grip


def train(policy, x, y, steps: int, batch: int, lr: float, seed: int) -> float:
    g = torch.Generator().manual_seed(seed)
    opt = torch.optim.AdamW(policy.parameters(), lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, steps)
    for _ in range(steps):
        i = torch.randint(len(x), (batch,), generator=g)
        loss = loss_fn(policy(x[i]), y[i])
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
    return float(loss.detach())


@torch.no_grad()
def rollout(policy, task: str, seed: int, max_steps: int, decay: float) -> bool:
    """One closed-loop episode; the executed action is the temporal ensemble of every chunk that
    covers the step (ACT), with the oracle's agent's weights and gripper threshold."""
    from videoworld.envs.tabletop import TabletopEnv

    env = TabletopEnv(task=task, cameras=(), max_episode_steps=max_steps)
    obs, _ = env.reset(seed=seed, options={"task": task})
    chunks: list[torch.Tensor] = []
    ok = False
    for _ in range(max_steps):
        x = features(obs["robot_obs"][None], obs["scene_obs"][None], TASK_NAMES.index(task))
        chunks = (chunks + [policy(x)[0]])[-policy.chunk :]  # oldest first
        action = to_action(temporal_ensemble(chunks, decay)).numpy().astype(np.float32)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            ok = bool(info["success"])
            break
    env.close()
    return ok


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default="data/robot", help="robot dataset root (its episodes/)")
    ap.add_argument("--steps", type=int, default=3000, help="training steps")
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--chunk", type=int, default=8)
    ap.add_argument("--decay", type=float, default=0.01, help="temporal-ensemble decay")
    ap.add_argument("--per-group", type=int, default=24, help="rollouts per task group")
    ap.add_argument("--max-steps", type=int, default=180, help="eval stage's step limit")
    ap.add_argument("--first-seed", type=int, default=100_000_000, help="eval stage's first seed")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--tasks", nargs="*", default=[], help="task names to roll out (default: all)")
    args = ap.parse_args(argv)

    torch.manual_seed(args.seed)
    t0 = time.time()
    episodes = load_episodes(Path(args.data) / "episodes" / "train")
    x, y = training_set(episodes, args.chunk)
    policy = StatePolicy(x.shape[1], args.chunk)
    last = train(policy, x, y, args.steps, args.batch, args.lr, args.seed)
    print(
        f"trained on {len(episodes)} episodes ({len(x)} steps), {args.steps} steps, "
        f"last batch loss {last:.4f}, {time.time() - t0:.0f} s",
        flush=True,
    )
    policy.eval()
    jobs = RobotEvalData(
        data_dir=Path(args.data),
        tasks=args.tasks or None,
        rollouts_per_group=args.per_group,
        first_seed=args.first_seed,
    ).jobs()  # the eval stage's seeds, checked against the recorded episodes'
    wins: dict[str, list[bool]] = {}
    for task in dict.fromkeys(j["task"] for j in jobs):
        mine = [j for j in jobs if j["task"] == task]
        res = [rollout(policy, task, j["seed"], args.max_steps, args.decay) for j in mine]
        wins.setdefault(mine[0]["group"], []).extend(res)
        print(f"  {task}: {sum(res)}/{len(res)}", flush=True)
    total = [r for v in wins.values() for r in v]
    row = ", ".join(f"{g} {100 * np.mean(v):.1f}" for g, v in wins.items())
    print(
        f"state policy success %: {row}; all {100 * np.mean(total):.1f} "
        f"({sum(total)}/{len(total)}); {time.time() - t0:.0f} s"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
