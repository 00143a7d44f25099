"""Which trainer precision a config's ``bf16-mixed`` means on the machine that runs it.

The CPU default configs train in ``bf16-mixed``: on a CPU with native bf16 matmuls (AVX-512 BF16
or AMX, through oneDNN) autocast is ~1.6x faster than fp32. On a CPU without them (AVX2 only,
e.g. the AMD EPYC some 2-core machines have) PyTorch emulates bf16 matmuls: measured 1.1-1.3 GFLOP/s
in bf16 against 105-147 in fp32 on such a machine (session 28, ``benchmarks.cpu_precision``), and
the robot tokenizer's fit took 6.8 s a step in bf16 against 0.71 in fp32.
:func:`resolve_precision` keeps the config's precision where it is fast and gives ``32-true`` on a
CPU without native bf16, with one line on stderr that says so.

``VW_CPU_BF16=1`` keeps bf16 on such a CPU (e.g. to compare); ``VW_CPU_BF16=0`` turns it off on
every CPU. GPUs are not touched: there the config's precision is used as written.
"""

from __future__ import annotations

import os
import sys

import torch

BF16_PRECISIONS = ("bf16-mixed", "bf16-true", "bf16")


def cpu_has_native_bf16() -> bool:
    """True when oneDNN runs bf16 matmuls natively here (AVX-512 BF16, AMX, or AVX-512 that
    oneDNN uses for bf16); False on an AVX2-only CPU, where bf16 matmuls are emulated."""
    env = os.environ.get("VW_CPU_BF16")
    if env in ("0", "1"):
        return env == "1"
    try:
        return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except (AttributeError, RuntimeError):  # a build without oneDNN: ask the CPU itself
        cpu = torch.cpu
        checks = ("_is_avx512_bf16_supported", "_is_amx_tile_supported")
        return any(getattr(cpu, name, lambda: False)() for name in checks)


def runs_on_cpu(accelerator: object) -> bool:
    """Whether a trainer with this ``accelerator`` setting trains on the CPU."""
    name = str(accelerator).lower()
    if name == "cpu":
        return True
    if name != "auto":
        return "cpu" in type(accelerator).__name__.lower()
    mps = getattr(torch.backends, "mps", None)
    return not torch.cuda.is_available() and not (mps is not None and mps.is_available())


def resolve_precision(precision: object, accelerator: object = "auto") -> object:
    """``precision`` as the config gives it, or ``"32-true"`` for a bf16 precision on a CPU
    without native bf16 (see the module docstring)."""
    if str(precision) not in BF16_PRECISIONS or not runs_on_cpu(accelerator):
        return precision
    if cpu_has_native_bf16():
        return precision
    print(
        f"videoworld: trainer.precision {precision!r} -> '32-true': this CPU has no native bf16 "
        f"(capability {torch.backends.cpu.get_cpu_capability()}), where bf16 matmuls run ~100x "
        "slower than fp32. Set VW_CPU_BF16=1 to keep bf16.",
        file=sys.stderr,
    )
    return "32-true"
