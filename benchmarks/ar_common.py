"""Helpers shared by the AR benchmarks: build the module of a config on random data."""

from __future__ import annotations

import time
from pathlib import Path

import torch
from omegaconf import OmegaConf

from videoworld.ar.module import ARModule

ROOT = Path(__file__).resolve().parents[1]


def module_from_config(
    config: str, model_overrides: dict | None = None, **overrides
) -> tuple[ARModule, dict]:
    """The ARModule of ``config`` (no tokenizer) and its data init args; ``model_overrides``
    replace fields of its ``model`` (the decoder's sizes and switches), ``overrides`` init args."""
    cfg = OmegaConf.load(ROOT / config)
    args = OmegaConf.to_container(cfg.model.init_args, resolve=False)
    args.update(tokenizer_ckpt=None, **overrides)
    if model_overrides:
        args["model"] = {**args.get("model", {}), **model_overrides}
    data = OmegaConf.to_container(cfg.data.init_args, resolve=False)
    return ARModule(**args), data


def load_trained(ckpt: Path, make_target: str, threads: int = 0) -> ARModule:
    """A trained AR checkpoint in eval mode without its tokenizer (``threads`` > 0 sets torch's),
    or a clear exit naming the target that makes it."""
    if not Path(ckpt).is_file():
        raise SystemExit(f"{ckpt} not found: run '{make_target}' first")
    if threads:
        torch.set_num_threads(threads)
    module = ARModule.load_from_checkpoint(ckpt, map_location="cpu", tokenizer_ckpt=None)
    return module.eval()


def random_batch(module: ARModule, batch_size: int, seed: int = 0) -> dict[str, torch.Tensor]:
    """A Go batch with ids drawn uniformly from the layout's ranges."""
    g = torch.Generator().manual_seed(seed)
    c = module.cfg
    h, w = c.grid
    batch = {"tokens": torch.randint(0, c.frame_vocab, (batch_size, 1 + c.H, h, w), generator=g)}
    if module.layout.with_codes:
        batch["codes"] = torch.randint(0, c.code_vocab, (batch_size, c.H), generator=g)
    return batch


def timeit(fn, repeats: int, warmup: int = 2) -> list[float]:
    """Seconds of each of ``repeats`` calls of ``fn`` after ``warmup`` untimed calls."""
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def matmul_peak(
    dtype: torch.dtype = torch.bfloat16, sizes=(512, 1024, 2048), seconds: float = 1.0
) -> float:
    """Best measured FLOP/s of a square matmul in ``dtype`` over ``sizes``."""
    best = 0.0
    for n in sizes:
        a, b = torch.randn(n, n).to(dtype), torch.randn(n, n).to(dtype)
        a @ b
        reps, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            a @ b
            reps += 1
        best = max(best, 2 * n**3 * reps / (time.perf_counter() - t0))
    return best
