"""AR generation speed: KV-cache decoding against full recompute, and milliseconds per Go move
(codes + next-frame tokens, batch 1, greedy) p50 / p95, at a config's model size, one slot per
forward call and with speculative checking of x_t's tokens as the guess for x_{t+1}.

    .venv/bin/python -m benchmarks.ar_generate --config configs/ar.yaml --moves 50
    .venv/bin/python -m benchmarks.ar_generate --ckpt runs/go/ar/checkpoints/best.ckpt

Without ``--ckpt`` the model is randomly initialised and the boards random (a random model does
not copy the board, so the speculative guess is rarely right); with ``--ckpt`` the trained model
plays the first boards of the val token shards (``--tokens``).
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

import numpy as np
import torch

from benchmarks.ar_common import load_trained, module_from_config, timeit
from videoworld.data.shards import first_members


def val_boards(tokens_dir: Path, n: int) -> torch.Tensor:
    """Frame 0 tokens [n, h, w] of the first ``n`` clips of a token split."""
    clips = first_members(tokens_dir, "tokens.npy", n, "make tokenizer")
    if len(clips) < n:
        raise FileNotFoundError(f"fewer than {n} clips in {tokens_dir}: run 'make tokenizer' first")
    return torch.from_numpy(np.stack([c[0] for c in clips])).long()


def percentile(values: list[float], q: float) -> float:
    values = sorted(values)
    return values[min(len(values) - 1, round(q / 100 * (len(values) - 1)))]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/ar.yaml")
    parser.add_argument("--moves", type=int, default=50, help="timed moves for p50/p95")
    parser.add_argument(
        "--batch-size", type=int, default=8, help="batch of the cache-vs-recompute comparison"
    )
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--ckpt", type=Path, default=None, help="a trained AR checkpoint")
    parser.add_argument("--tokens", type=Path, default=Path("data/go/tokens/val"))
    args = parser.parse_args()

    torch.manual_seed(0)
    if args.ckpt:
        module = load_trained(args.ckpt, "make ar")
        args.config = str(args.ckpt)
    else:
        module, _ = module_from_config(args.config)
    module.eval()
    c = module.cfg
    steps = sum(s.forced is None for s in module.template)
    print(
        f"config {args.config}: d={module.net.cfg.d_model} L={module.net.cfg.n_layers}, prefix "
        f"{module.layout.prefix_len} ids, {len(module.template)} generated ids ({steps} sampled: "
        f"{c.H} codes + {c.tokens_per_frame} frame tokens)"
    )
    for threads in args.threads:
        torch.set_num_threads(threads)
        boards = torch.randint(0, c.frame_vocab, (args.batch_size, *c.grid))
        cached = timeit(
            lambda b=boards: module.generate_move(b, use_cache=True, speculative=False), 3, warmup=1
        )
        full = timeit(lambda b=boards: module.generate_move(b, use_cache=False), 3, warmup=1)
        speedup = statistics.median(full) / statistics.median(cached)
        print(
            f"[{threads} thread(s)] batch {args.batch_size}: KV cache {statistics.median(cached) * 1e3:.1f} ms, "
            f"full recompute {statistics.median(full) * 1e3:.1f} ms per move -> {speedup:.1f}x"
        )
        if args.ckpt:
            moves = iter(val_boards(args.tokens, args.moves + 3)[:, None])
        else:
            moves = iter(torch.randint(0, c.frame_vocab, (args.moves + 3, 1, *c.grid)))
        boards = list(moves)
        for speculative in (False, True):
            it = iter(boards)
            times = [
                t * 1e3
                for t in timeit(
                    lambda it=it, s=speculative: module.generate_move(next(it), speculative=s),
                    args.moves,
                    warmup=3,
                )
            ]
            print(
                f"[{threads} thread(s)] ms per Go move (batch 1, speculative={speculative}): "
                f"p50 {percentile(times, 50):.1f}, p95 {percentile(times, 95):.1f} over "
                f"{args.moves} moves"
            )


if __name__ == "__main__":
    main()
