"""One attention layer's forward + backward on the CPU in three numerics (issue 6's share of the
bf16 peak): the fp32 flash kernel (``cpu_attention: fp32``, the default), explicit bf16 matmuls
and softmax (``cpu_attention: bf16``, :meth:`Attention._attend_matmul`), and bf16 matmuls with an
fp32 softmax (GPU flash attention's numerics; not an option of the model). At the CPU default's
shapes, eager and compiled, with each output's largest difference from the fp32 kernel::

    .venv/bin/python -m benchmarks.attention_numerics --threads 2
"""

from __future__ import annotations

import argparse
import time

import torch
import torch.nn.functional as F

from videoworld.ar.model import Attention


def fp32_kernel(q, k, v):
    with torch.autocast("cpu", enabled=False):
        return F.scaled_dot_product_attention(q.float(), k.float(), v.float(), is_causal=True)


def bf16_matmuls(q, k, v):
    return Attention._attend_matmul(q.bfloat16(), k.bfloat16(), v.bfloat16(), 0.0)


def bf16_matmuls_fp32_softmax(q, k, v):
    q, k, v = q.bfloat16(), k.bfloat16(), v.bfloat16()
    t = q.shape[-2]
    scores = (q @ k.transpose(-1, -2)).float() * q.shape[-1] ** -0.5
    causal = torch.ones(t, t, dtype=torch.bool).tril()
    att = torch.softmax(scores.masked_fill(~causal, float("-inf")), dim=-1)
    return att.to(v.dtype) @ v


VARIANTS = {
    "fp32 flash kernel": fp32_kernel,
    "bf16 matmuls and softmax": bf16_matmuls,
    "bf16 matmuls, fp32 softmax": bf16_matmuls_fp32_softmax,
}


def time_ms(fn, q, k, v, steps: int, rounds: int) -> float:
    """Best of ``rounds`` mean times of ``steps`` forward + backward passes, after 3 warm-ups."""
    for _ in range(3):
        fn(q, k, v).float().sum().backward()
    best = float("inf")
    for _ in range(rounds):
        start = time.perf_counter()
        for _ in range(steps):
            fn(q, k, v).float().sum().backward()
        best = min(best, (time.perf_counter() - start) / steps * 1e3)
    return best


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--shape", type=int, nargs=4, default=[32, 3, 138, 64], help="B heads T d")
    p.add_argument("--steps", type=int, default=10)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--threads", type=int, default=2)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    q, k = (torch.randn(*args.shape, requires_grad=True) for _ in range(2))
    v = torch.randn(*args.shape, dtype=torch.bfloat16, requires_grad=True)
    with torch.no_grad():
        ref = fp32_kernel(q, k, v).float()
    print("| attention | eager ms | compiled ms | largest difference from the fp32 kernel |")
    print("|---|---|---|---|")
    for name, fn in VARIANTS.items():
        eager = time_ms(fn, q, k, v, args.steps, args.rounds)
        compiled = time_ms(torch.compile(fn), q, k, v, args.steps, args.rounds)
        with torch.no_grad():
            diff = float((fn(q, k, v).float() - ref).abs().max())
        print(f"| {name} | {eager:.1f} | {compiled:.1f} | {diff:.3f} |")


if __name__ == "__main__":
    main()
