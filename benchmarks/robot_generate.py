"""Robot AR generation speed: one closed-loop step (H codes + the next image's tokens, greedy, KV
cache) from real val histories of a trained robot AR, one slot per forward call against
speculative checking of the last image's tokens as the guess for the next image's.

    .venv/bin/python -m benchmarks.robot_generate --ckpt runs/robot/ar/checkpoints/best.ckpt

Prints ms per step (p50 / p95) at batch 1 and at the eval's rollout batch, and whether both ways
generate the same ids (they must: the guess is only checked, never trusted).
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

import torch

from benchmarks.ar_common import load_trained, timeit
from benchmarks.ar_generate import percentile
from videoworld.ar.module import ARModule
from videoworld.ar.robot_data import ARRobotData


def val_histories(module: ARModule, data_dir: Path, n: int) -> dict:
    """The first ``n`` K-step val windows: tokens, codes and instructions of steps 1..K."""
    data = ARRobotData(
        data_dir=data_dir,
        batch_size=n,
        steps=module.cfg.steps,
        ldm="codes" if module.layout.with_codes else "none",
    )
    data.setup("validate")
    return next(iter(data.val_dataloader()))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ckpt", type=Path, required=True, help="a trained robot AR checkpoint")
    parser.add_argument("--data", type=Path, default=Path("data/robot"))
    parser.add_argument("--steps", type=int, default=30, help="timed steps per setting")
    parser.add_argument("--batch-sizes", type=int, nargs="+", default=[1, 12])
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    module = load_trained(args.ckpt, "make ar DOMAIN=robot", args.threads)
    batch = val_histories(module, args.data, max(args.batch_sizes))
    k = module.cfg.steps
    print(
        f"{args.ckpt}: d={module.net.cfg.d_model} L={module.net.cfg.n_layers}, K={k}, "
        f"{len(module.template)} generated ids per step, {args.threads} thread(s)"
    )
    for bs in args.batch_sizes:
        tokens = batch["tokens"][:bs, : k - 1]  # the closed loop's K-1 observed steps
        codes = batch["codes"][:bs, : k - 2] if "codes" in batch and k > 2 else None
        words = list(batch["instruction"][:bs])
        outs, medians = {}, {}
        for speculative in (False, True):

            def step(s=speculative, t=tokens, c=codes, w=words):
                return module.generate_step(t, c, w, speculative=s)

            outs[speculative] = step()
            times = [t * 1e3 for t in timeit(step, args.steps, warmup=2)]
            medians[speculative] = statistics.median(times)
            print(
                f"batch {bs}, speculative={speculative}: p50 {percentile(times, 50):.1f} ms, "
                f"p95 {percentile(times, 95):.1f} ms per step"
            )
        same = all(torch.equal(outs[False][key], outs[True][key]) for key in outs[False])
        print(
            f"batch {bs}: speculative is {medians[False] / medians[True]:.2f}x faster; "
            f"same ids: {same}"
        )


if __name__ == "__main__":
    main()
