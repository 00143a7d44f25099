"""Measure the scripted expert's success rate per task on seeded episodes (no rendering).

Issue 9 asks for >= 95% on every one of the 12 CALVIN tasks VideoWorld reports (Push,
Open/Close, Turn on/off) over 100 seeded episodes. Episode ``i`` of task ``k`` is reset with seed
``seed + 1000 * k + i``, so the table is reproducible. Usage::

    python -m data_recipes.robot_expert_eval --episodes 100 --workers 2
"""

from __future__ import annotations

import argparse
import json
import time
from multiprocessing import get_context


def _run_task(args: tuple[str, int, int, int, str]) -> dict:
    from videoworld.envs.expert import run_expert_episode
    from videoworld.envs.tabletop import TabletopEnv
    from videoworld.envs.tasks import TASK_NAMES

    task, episodes, seed, max_steps, motion = args
    env = TabletopEnv(task=task, cameras=(), max_episode_steps=max_steps)
    base = seed + 1000 * TASK_NAMES.index(task)
    results = [run_expert_episode(env, base + i, motion=motion) for i in range(episodes)]
    env.close()
    ok = [r for r in results if r["success"]]
    return {
        "task": task,
        "episodes": episodes,
        "successes": len(ok),
        "rate": len(ok) / max(episodes, 1),
        "mean_steps": sum(r["steps"] for r in ok) / max(len(ok), 1),
        "failed_seeds": [base + i for i, r in enumerate(results) if not r["success"]],
    }


def evaluate(
    tasks: list[str],
    episodes: int = 100,
    seed: int = 0,
    workers: int = 1,
    max_steps: int = 360,
    progress: bool = True,
    motion: str = "sequential",
) -> list[dict]:
    """Success rate of the scripted expert for each task (one process per task, ``workers`` at
    once); ``motion`` as :class:`videoworld.envs.expert.ScriptedExpert`'s."""
    jobs = [(t, episodes, seed, max_steps, motion) for t in tasks]
    if workers <= 1:
        it = map(_run_task, jobs)
        rows = []
        for row in it:
            rows.append(row)
            if progress:
                print(f"  {row['task']}: {row['successes']}/{row['episodes']}", flush=True)
        return rows
    with get_context("spawn").Pool(workers) as pool:
        rows = []
        for row in pool.imap(_run_task, jobs):
            rows.append(row)
            if progress:
                print(f"  {row['task']}: {row['successes']}/{row['episodes']}", flush=True)
    return rows


def format_table(rows: list[dict]) -> str:
    from videoworld.envs.tasks import TASKS

    lines = ["| task | group | success | rate % | mean steps |", "|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r['task']} | {TASKS[r['task']].group} | {r['successes']}/{r['episodes']} "
            f"| {100 * r['rate']:.1f} | {r['mean_steps']:.0f} |"
        )
    groups: dict[str, list[dict]] = {}
    for r in rows:
        groups.setdefault(TASKS[r["task"]].group, []).append(r)
    for g, rs in groups.items():
        s, n = sum(r["successes"] for r in rs), sum(r["episodes"] for r in rs)
        lines.append(f"| **{g}** | | {s}/{n} | {100 * s / max(n, 1):.1f} | |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from videoworld.envs.expert import MOTIONS
    from videoworld.envs.tasks import TASK_NAMES

    ap = argparse.ArgumentParser(prog="robot-expert-eval", description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=100, help="seeded episodes per task")
    ap.add_argument(
        "--seed", type=int, default=0, help="base seed (episode i of task k: seed + 1000k + i)"
    )
    ap.add_argument(
        "--tasks", nargs="*", default=list(TASK_NAMES), help="task names (default: all 12)"
    )
    ap.add_argument("--workers", type=int, default=1, help="processes (one task per process)")
    ap.add_argument("--max-steps", type=int, default=360, help="episode limit (CALVIN: 360)")
    ap.add_argument("--motion", choices=MOTIONS, default="sequential", help="expert motion")
    ap.add_argument("--min-rate", type=float, default=0.95, help="exit 1 if a task is below this")
    ap.add_argument("--json", type=str, default="", help="also write the rows to this JSON file")
    args = ap.parse_args(argv)
    bad = [t for t in args.tasks if t not in TASK_NAMES]
    if bad:
        ap.error(f"unknown tasks {bad}: choose from {', '.join(TASK_NAMES)}")
    t0 = time.time()
    rows = evaluate(
        args.tasks, args.episodes, args.seed, args.workers, args.max_steps, motion=args.motion
    )
    print(format_table(rows))
    print(f"{sum(r['episodes'] for r in rows)} episodes in {time.time() - t0:.0f} s")
    for r in rows:
        if r["failed_seeds"]:
            print(f"failed seeds {r['task']}: {r['failed_seeds'][:20]}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0 if all(r["rate"] >= args.min_rate for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
