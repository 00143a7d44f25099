"""Time to tokenize 10k frames with the frame tokenizer (encode, and decode back), on this machine.

Uses a trained checkpoint when given (``--ckpt runs/go/tokenizer/checkpoints/best.ckpt``),
otherwise the CPU default config (``configs/tokenizer.yaml``) with random weights: the time does
not depend on the weights. Frames are rendered Go boards at the model's image size (random
positions; any frames would do). Prints one line per setting; copy them to docs/BENCHMARKS.md
with the machine and the date.

Run: ``.venv/bin/python benchmarks/tokenize_bench.py [--ckpt PATH] [--frames 10000]``
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np
import torch
import yaml


def load_module(ckpt: Path | None, config: Path):
    from videoworld.tokenizer.module import TokenizerModule

    if ckpt is not None:
        if not ckpt.is_file():
            raise FileNotFoundError(
                f"tokenizer checkpoint {ckpt} not found: run 'make tokenizer' first"
            )
        return TokenizerModule.load_from_checkpoint(ckpt, map_location="cpu").eval(), str(ckpt)
    args = yaml.safe_load(config.read_text())["model"]["init_args"]
    return TokenizerModule(**args).eval(), f"{config} (random weights)"


def board_frames(n: int, size: int, seed: int = 0) -> torch.Tensor:
    """``n`` rendered boards of random positions (stone density uniform in 0..60%) [n, 3, S, S]."""
    from videoworld.go.render import get_renderer

    rng = np.random.default_rng(seed)
    density = rng.uniform(0, 0.6, size=(n, 1, 1))
    stones = rng.random((n, 9, 9)) < density
    grids = np.where(stones, rng.integers(1, 3, size=(n, 9, 9)), 0)
    frames = get_renderer(size, 9).render_many(grids)
    return torch.from_numpy(frames).permute(0, 3, 1, 2).contiguous()


def bench(fn, batches: list[torch.Tensor]) -> float:
    fn(batches[0][:8])  # warm-up
    start = time.perf_counter()
    for b in batches:
        fn(b)
    return time.perf_counter() - start


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--ckpt", type=Path, default=None)
    p.add_argument("--config", type=Path, default=Path("configs/tokenizer.yaml"))
    p.add_argument("--frames", type=int, default=10_000)
    p.add_argument("--batch", type=int, default=256)
    p.add_argument(
        "--threads",
        type=int,
        nargs="*",
        default=None,
        help="torch thread counts to try (default: 1 and all cores)",
    )
    args = p.parse_args(argv)
    module, source = load_module(args.ckpt, args.config)
    size = module.cfg.image_size
    frames = board_frames(args.frames, size)
    batches = list(frames.split(args.batch))
    print(
        f"# tokenizer {source}: {size} px -> {module.grid} tokens, {module.codebook_size} ids; "
        f"{args.frames} frames, batch {args.batch}; torch {torch.__version__}, "
        f"{platform.processor() or platform.machine()}, {torch.get_num_threads()} threads max"
    )
    threads = args.threads or sorted({1, torch.get_num_threads()})
    id_batches = [module.encode(b) for b in batches]
    for n in threads:
        torch.set_num_threads(n)
        t_enc = bench(module.encode, batches)
        t_dec = bench(module.decode, id_batches)
        print(
            f"threads={n}: encode {args.frames} frames {t_enc:.2f} s ({args.frames / t_enc:.0f} "
            f"frames/s); decode {t_dec:.2f} s ({args.frames / t_dec:.0f} frames/s)"
        )


if __name__ == "__main__":
    main()
