"""Does this CPU run bf16 natively? Its capability, oneDNN's bf16 flag, the precision that the CPU
configs' ``bf16-mixed`` resolves to here (``videoworld.precision``), and square-matmul GFLOP/s in
fp32, in bf16 and under bf16 autocast.

    .venv/bin/python -m benchmarks.cpu_precision [--sizes 256 512] [--seconds 1.0] [--threads 2]

Where bf16 is emulated (AVX2) a bf16 matmul of 512 takes ~0.3 s, so keep the sizes small.
"""

from __future__ import annotations

import argparse

import torch

from benchmarks.ar_common import matmul_peak
from videoworld.precision import cpu_has_native_bf16, resolve_precision

DTYPES = (torch.float32, torch.bfloat16)


def autocast_gflops(n: int, seconds: float) -> float:
    """GFLOP/s of an fp32 n x n matmul under CPU bf16 autocast, as ``bf16-mixed`` runs it."""
    with torch.autocast("cpu", dtype=torch.bfloat16):
        return matmul_peak(torch.float32, sizes=(n,), seconds=seconds) / 1e9


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--sizes", type=int, nargs="+", default=[256, 512])
    p.add_argument("--seconds", type=float, default=1.0)
    p.add_argument("--threads", type=int, default=2)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    print(
        f"torch {torch.__version__}, capability {torch.backends.cpu.get_cpu_capability()}, "
        f"native bf16 {cpu_has_native_bf16()}, threads {torch.get_num_threads()}"
    )
    print(f"bf16-mixed on the CPU resolves to {resolve_precision('bf16-mixed', 'cpu')!r}")
    for n in args.sizes:
        f32, bf16 = (matmul_peak(dt, sizes=(n,), seconds=args.seconds) / 1e9 for dt in DTYPES)
        auto = autocast_gflops(n, args.seconds)
        print(
            f"n={n}: fp32 {f32:.1f} GFLOP/s, bf16 {bf16:.1f}, bf16 autocast {auto:.1f} "
            f"(bf16 / fp32 = {bf16 / f32:.3f})"
        )


if __name__ == "__main__":
    main()
