"""AR generation speed: KV-cache decoding against full recompute, and milliseconds per Go move
(codes + next-frame tokens, batch 1, greedy) p50 / p95, at a config's model size.

    .venv/bin/python -m benchmarks.ar_generate --config configs/ar.yaml --moves 50
"""

from __future__ import annotations

import argparse
import statistics

import torch

from benchmarks.ar_common import module_from_config, timeit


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
    args = parser.parse_args()

    torch.manual_seed(0)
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
        cached = timeit(lambda b=boards: module.generate_move(b, use_cache=True), 3, warmup=1)
        full = timeit(lambda b=boards: module.generate_move(b, use_cache=False), 3, warmup=1)
        speedup = statistics.median(full) / statistics.median(cached)
        print(
            f"[{threads} thread(s)] batch {args.batch_size}: KV cache {statistics.median(cached) * 1e3:.1f} ms, "
            f"full recompute {statistics.median(full) * 1e3:.1f} ms per move -> {speedup:.1f}x"
        )
        one = torch.randint(0, c.frame_vocab, (1, *c.grid))
        times = [
            t * 1e3 for t in timeit(lambda b=one: module.generate_move(b), args.moves, warmup=3)
        ]
        print(
            f"[{threads} thread(s)] ms per Go move (batch 1): p50 {percentile(times, 50):.1f}, "
            f"p95 {percentile(times, 95):.1f} over {args.moves} moves"
        )


if __name__ == "__main__":
    main()
