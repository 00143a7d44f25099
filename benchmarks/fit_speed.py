"""Seconds per training step of a stage's real fit: ``videoworld fit`` on the real shards, with
Lightning, data loading and logging, as ``make`` runs it (not the loss alone, as
``benchmarks.ldm_step`` and ``benchmarks.ar_train`` time it).

Each setting runs ``videoworld fit --config C --trainer.max_steps N`` in a fresh process, writing
to a temporary ``VW_RUNS`` (the stage's checkpoints and logs under ``runs/`` are not touched), with
validation off. The step time is read from the wall times of the ``train/loss`` scalars in the
TensorBoard events, from the first logged step at or after ``--skip`` to the last: start-up, the
first steps and the final checkpoint are left out. Settings (``--set``) are extra CLI arguments
of one run, separated by spaces; the runs alternate over ``--rounds``.

Run::

    .venv/bin/python -m benchmarks.fit_speed --config configs/robot/tokenizer.yaml --steps 200 \\
        --set "" "--data.init_args.num_workers 1" --threads 2

It needs the stage's inputs (``make data DOMAIN=robot`` for the robot tokenizer, and so on).
"""

from __future__ import annotations

import argparse
import os
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path
from statistics import median

ROOT = Path(__file__).resolve().parents[1]


def step_seconds(events_dir: Path, skip: int, tag: str = "train/loss") -> tuple[float, int]:
    """(seconds per step, steps measured) from the wall times of ``tag`` in ``events_dir``."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    files = sorted(events_dir.rglob("events.out.tfevents.*"))
    points = []
    for f in files:
        acc = EventAccumulator(str(f), size_guidance={"scalars": 0})
        acc.Reload()
        if tag in acc.Tags()["scalars"]:
            points += [(s.step, s.wall_time) for s in acc.Scalars(tag)]
    points = sorted(p for p in points if p[0] >= skip)
    if len(points) < 2:
        raise RuntimeError(
            f"fewer than 2 '{tag}' points at step >= {skip} in {events_dir}: "
            "raise --steps or lower --skip (the config's log_every_n_steps sets the spacing)"
        )
    (s0, t0), (s1, t1) = points[0], points[-1]
    return (t1 - t0) / (s1 - s0), s1 - s0


def run_once(config: Path, steps: int, extra: list[str], threads: int, skip: int) -> float:
    with tempfile.TemporaryDirectory(prefix="fit_speed_") as tmp:
        env = dict(os.environ, VW_RUNS=tmp, OMP_NUM_THREADS=str(threads))
        cmd = [
            str(Path(sys.executable).with_name("videoworld")),
            "fit",
            "--config",
            str(config),
            "--trainer.max_steps",
            str(steps),
            "--trainer.limit_val_batches",
            "0",
            "--trainer.enable_progress_bar",
            "false",
            *extra,
        ]
        proc = subprocess.run(cmd, env=env, cwd=ROOT, capture_output=True, text=True)
        if proc.returncode:
            sys.stderr.write(proc.stderr[-4000:])
            raise SystemExit(f"fit failed (rc {proc.returncode}): {shlex.join(cmd)}")
        return step_seconds(Path(tmp), skip)[0]


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--config", type=Path, required=True)
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--skip", type=int, default=40, help="steps left out at the start")
    p.add_argument("--set", nargs="+", default=[""], help="CLI arguments of each setting")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--rounds", type=int, default=1)
    args = p.parse_args(argv)
    if not args.config.is_file():
        raise SystemExit(f"config {args.config} not found")
    times: dict[str, list[float]] = {s: [] for s in args.set}
    for _ in range(args.rounds):
        for setting in args.set:
            sec = run_once(args.config, args.steps, shlex.split(setting), args.threads, args.skip)
            times[setting].append(sec)
            print(f"  {setting or '(config as is)'}: {sec * 1e3:.1f} ms/step", flush=True)
    print(f"{args.config}, {args.threads} threads, steps {args.skip}-{args.steps}:")
    for setting, ts in times.items():
        print(
            f"{setting or '(config as is)'}: median {median(ts) * 1e3:.1f} ms/step "
            f"({', '.join(f'{t * 1e3:.1f}' for t in ts)})"
        )


if __name__ == "__main__":
    main()
