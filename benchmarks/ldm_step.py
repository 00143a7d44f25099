"""Training step time of an LDM config (issue 5): ``LDMModule.loss``, backward, and a step of the
optimiser that ``configure_optimizers`` builds, on random uint8 clips of the config's shape.

Run::

    .venv/bin/python -m benchmarks.ldm_step --overrides '{"code_table": false}' --threads 1

``--overrides`` is JSON over the model arguments of ``--config`` (default ``configs/ldm.yaml``).
Prints the mean seconds per step and per optimiser step over ``--steps`` after two warm-up steps.
``--bf16`` runs the loss under CPU bf16 autocast, as ``trainer.precision: bf16-mixed`` does.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch
import yaml

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--config", type=Path, default=ROOT / "configs/ldm.yaml")
    p.add_argument("--overrides", default="{}", help="JSON over the model arguments")
    p.add_argument("--batch-size", type=int, default=16)
    p.add_argument("--steps", type=int, default=10)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--bf16", action="store_true", help="bf16 autocast (bf16-mixed)")
    args = p.parse_args(argv)
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    from videoworld.ldm.module import LDMModule

    init = yaml.safe_load(args.config.read_text())["model"]["init_args"]
    init.update(json.loads(args.overrides))
    module = LDMModule(**init)
    opt = module.configure_optimizers()["optimizer"]
    size, t = init["image_size"], 1 + init["H"]
    frames = torch.randint(0, 256, (args.batch_size, t, 3, size, size), dtype=torch.uint8)
    step_s, opt_s = [], []
    for i in range(args.steps + 2):
        t0 = time.perf_counter()
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=args.bf16):
            loss = module.loss(frames)[0]
        opt.zero_grad()
        loss.backward()
        t1 = time.perf_counter()
        opt.step()
        t2 = time.perf_counter()
        if i >= 2:
            step_s.append(t2 - t0)
            opt_s.append(t2 - t1)
    out = {
        "config": str(
            args.config.relative_to(ROOT) if args.config.is_relative_to(ROOT) else args.config
        ),
        "overrides": json.loads(args.overrides),
        "params": sum(q.numel() for q in module.parameters()),
        "threads": args.threads,
        "bf16": args.bf16,
        "step_s": round(sum(step_s) / len(step_s), 4),
        "optimizer_step_s": round(sum(opt_s) / len(opt_s), 4),
    }
    print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
