"""AR training throughput: tokens/s of a config's model, its share of the measured matmul peak (in
bf16; in fp32 on a CPU without native bf16, where the fits train in fp32), and the
LightningModule's step time against a plain PyTorch loop on the same model and batch.

It also times the step's matrix products alone, at their own shapes (the ceiling: the share of
peak that a step doing nothing but its GEMMs would reach).

    .venv/bin/python -m benchmarks.ar_train --config configs/ar.yaml --steps 20 [--rounds 3]

The Lightning comparison alternates the two loops ``--rounds`` times and times Lightning's whole
loop iteration (batch fetch, hooks, logging and the step), not just the step inside the hooks.
"""

from __future__ import annotations

import argparse
import statistics
import time

import lightning as L
import torch

from benchmarks.ar_common import matmul_peak, module_from_config, random_batch, timeit
from videoworld.precision import resolve_precision

#: the precision the fits take on this CPU: bf16-mixed, or 32-true where bf16 is emulated
#: (``videoworld.precision``), and its matmul dtype
PRECISION = resolve_precision("bf16-mixed", "cpu")
DTYPE = torch.bfloat16 if PRECISION == "bf16-mixed" else torch.float32


def train_flops(module, batch_size: int) -> float:
    """Forward + backward FLOPs of one step (3x forward: matmuls of trunk, attention and head)."""
    cfg, t = module.net.cfg, module.layout.seq_len - 1
    trunk = 2 * module.net.num_params() * t
    attention = cfg.n_layers * 2 * t * t * cfg.d_model  # causal QK^T and AV
    head = 0
    for kind, pos in module.target_pos.items():
        lo, hi = (
            module.vocab.range(kind) if module.hparams.constrained_loss else (0, module.vocab.size)
        )
        head += 2 * cfg.d_model * (hi - lo) * len(pos)
    return 3 * batch_size * (trunk + attention + head)


def step_gemms(module, batch_size: int) -> list[tuple[int, int, int, int]]:
    """The (batch, m, k, n) of every matrix product of one training step, forward and backward:
    the linears, the output head over each target kind's range, and attention's two products
    over the full t x t scores (on CPU the step runs those inside the fp32 flash kernel; here
    they are timed as GEMMs in the fits' dtype, as the ceiling)."""
    cfg, t = module.net.cfg, module.layout.seq_len - 1
    m, d, hd = batch_size * t, cfg.d_model, cfg.d_model // cfg.n_heads
    bh = batch_size * cfg.n_heads
    linears = [(m, d, 3 * d), (m, d, d), (m, d, 2 * cfg.hidden), (m, cfg.hidden, d)]
    linears *= cfg.n_layers
    for kind, pos in module.target_pos.items():
        lo, hi = (
            module.vocab.range(kind) if module.hparams.constrained_loss else (0, module.vocab.size)
        )
        linears.append((batch_size * len(pos), d, hi - lo))
    out = [g for rows, k, n in linears for g in ((1, rows, k, n), (1, rows, n, k), (1, n, rows, k))]
    per_layer = [(bh, t, hd, t), (bh, t, t, hd)]  # forward: q k^T, att v
    per_layer += [(bh, t, hd, t), (bh, t, t, hd), (bh, t, t, hd), (bh, t, t, hd)]  # backward
    return out + per_layer * cfg.n_layers  # the linears' triples: forward, dX, dW


def gemm_seconds(shapes, repeats: int = 10) -> float:
    """Median seconds of running all ``shapes`` once each, in the fits' dtype."""
    mats = [
        (torch.randn(b, m, k).to(DTYPE), torch.randn(b, k, n).to(DTYPE)) for b, m, k, n in shapes
    ]

    def run():
        for a, b in mats:
            torch.bmm(a, b)

    return statistics.median(timeit(run, repeats))


def plain_step_fn(module, batch, clip: float):
    opt = torch.optim.AdamW(module.net.parameters(), lr=1e-4, betas=(0.9, 0.98), weight_decay=0.0)

    def step():
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=DTYPE == torch.bfloat16):
            loss, _ = module.loss(batch)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(module.net.parameters(), clip)
        opt.step()
        opt.zero_grad(set_to_none=True)

    return step


class _StepTimer(L.Callback):
    """Each training batch's start and end time: ``end - start`` is the step inside Lightning's
    hooks; ``start[i + 1] - start[i]`` is one whole loop iteration (fetch, hooks, logging, step)."""

    def __init__(self) -> None:
        self.starts: list[float] = []
        self.ends: list[float] = []

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx):
        self.starts.append(time.perf_counter())

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx):
        self.ends.append(time.perf_counter())


def lightning_step_times(
    module, batch, steps: int, clip: float, warmup: int = 3
) -> tuple[list[float], list[float]]:
    """(hook-to-hook step times, whole-iteration times) of ``steps`` steps of ``Trainer.fit``
    after ``warmup`` untimed ones, on the same in-memory batch as the plain loop."""
    timer = _StepTimer()
    total = warmup + steps + 1  # one more start closes the last timed iteration
    trainer = L.Trainer(
        accelerator="cpu",
        precision=PRECISION,
        max_steps=total,
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        gradient_clip_val=clip,
        log_every_n_steps=20,
        limit_val_batches=0,
        callbacks=[timer],
    )
    loader = torch.utils.data.DataLoader([batch] * total, batch_size=None)
    module.hparams.image_every_n_steps = 0
    trainer.fit(module, loader)
    inside = [e - s for s, e in zip(timer.starts, timer.ends)][warmup : warmup + steps]
    loop = [b - a for a, b in zip(timer.starts, timer.starts[1:])][warmup : warmup + steps]
    return inside, loop


def compare_lightning(module, batch, steps: int, clip: float, rounds: int) -> list[dict]:
    """``rounds`` alternations of the plain loop and ``Trainer.fit``, ``steps`` timed steps each,
    so that drift of the machine's speed falls on both alike: each round's medians and ratio."""
    out = []
    for r in range(rounds):
        plain = statistics.median(timeit(plain_step_fn(module, batch, clip), steps, warmup=3))
        inside, loop = lightning_step_times(module, batch, steps, clip)
        out.append(
            {
                "plain": plain,
                "inside": statistics.median(inside),
                "loop": statistics.median(loop),
            }
        )
        o = out[-1]
        print(
            f"  round {r + 1}: plain {plain * 1e3:.1f} ms, Lightning {o['loop'] * 1e3:.1f} ms per "
            f"iteration ({o['inside'] * 1e3:.1f} inside the batch hooks): "
            f"{o['loop'] / plain:.3f}x"
        )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/ar.yaml")
    parser.add_argument("--batch-size", type=int, default=0, help="0 = the config's")
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--clip", type=float, default=1.0)
    parser.add_argument("--threads", type=int, default=0, help="0 = torch's default")
    parser.add_argument("--no-lightning", action="store_true", help="skip the Lightning comparison")
    parser.add_argument(
        "--rounds", type=int, default=3, help="alternations of plain loop and Lightning"
    )
    parser.add_argument(
        "--compile",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="torch.compile the loss's transformer or not (default: the config's model.compile)",
    )
    parser.add_argument(
        "--cpu-attention",
        choices=("fp32", "bf16"),
        default=None,
        help="override the model's cpu_attention (default: the config's)",
    )
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)

    torch.manual_seed(0)
    model = {"cpu_attention": args.cpu_attention} if args.cpu_attention else None
    compiled = {} if args.compile is None else {"compile": args.compile}
    module, data = module_from_config(args.config, model, **compiled)
    bs = args.batch_size or int(data.get("batch_size", 32))
    batch = random_batch(module, bs)
    tokens = bs * (module.layout.seq_len - 1)
    print(
        f"config {args.config}: d={module.net.cfg.d_model} L={module.net.cfg.n_layers} "
        f"params {module.net.num_params() / 1e6:.2f}M (+{(module.net.num_params(True) - module.net.num_params()) / 1e6:.2f}M "
        f"embeddings), vocab {module.vocab.size}, seq {module.layout.seq_len}, batch {bs}, threads {torch.get_num_threads()}, "
        f"cpu_attention {module.net.cfg.cpu_attention}, compile {module.hparams.compile}"
    )
    kind = "bf16" if DTYPE == torch.bfloat16 else "fp32"
    peak32 = matmul_peak(torch.float32)
    if kind == "bf16":
        peak = matmul_peak(torch.bfloat16)
        print(f"matmul peak: bf16 {peak / 1e9:.1f} GFLOP/s, fp32 {peak32 / 1e9:.1f} GFLOP/s")
    else:  # bf16 is emulated here (~1 GFLOP/s): timing its peak would take minutes and mean nothing
        peak = peak32
        print(
            f"matmul peak: fp32 {peak32 / 1e9:.1f} GFLOP/s (no native bf16: the fits take 32-true)"
        )

    if module.hparams.compile:  # the first step compiles: timed apart
        t0 = time.perf_counter()
        plain_step_fn(module, batch, args.clip)()
        print(f"torch.compile: first step {time.perf_counter() - t0:.1f} s")
    plain = timeit(plain_step_fn(module, batch, args.clip), args.steps, warmup=3)
    p_med = statistics.median(plain)
    # the peak moves between runs (e.g. 725-801 GFLOP/s in one session); measured again right
    # after the loop, the higher of the two is the one the share is taken of (the lower share)
    again = matmul_peak(DTYPE)
    if again > peak:
        print(f"matmul peak after the loop: {kind} {again / 1e9:.1f} GFLOP/s (the share uses it)")
        peak = again
    flops = train_flops(module, bs)
    print(
        f"plain loop: {p_med * 1e3:.1f} ms/step (median of {args.steps}), {tokens / p_med:,.0f} tokens/s, "
        f"{flops / p_med / 1e9:.1f} GFLOP/s = {100 * flops / p_med / peak:.1f}% of {kind} peak "
        f"(model FLOPs {flops / 1e9:.2f} G/step)"
    )

    g_sec = gemm_seconds(step_gemms(module, bs))
    print(
        f"GEMMs alone: {g_sec * 1e3:.1f} ms/step = the ceiling, {100 * flops / g_sec / peak:.1f}% "
        f"of {kind} peak; the rest of the step (norms, RoPE, softmax, SwiGLU, loss, optimiser) "
        f"{(p_med - g_sec) * 1e3:.1f} ms"
    )
    if args.no_lightning:
        return
    print(f"LightningModule against the plain loop, {args.rounds} alternating rounds:")
    rounds = compare_lightning(module, batch, args.steps, args.clip, args.rounds)
    ratios = sorted(r["loop"] / r["plain"] for r in rounds)
    l_med = statistics.median(r["loop"] for r in rounds)
    print(
        f"LightningModule: {l_med * 1e3:.1f} ms per iteration (median of the rounds), "
        f"{tokens / l_med:,.0f} tokens/s; Lightning / plain = {statistics.median(ratios):.3f}x "
        f"(median of {len(ratios)} rounds; range {ratios[0]:.3f}-{ratios[-1]:.3f}x)"
    )


if __name__ == "__main__":
    main()
