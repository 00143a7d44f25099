"""AR training throughput: tokens/s of a config's model, its share of the measured bf16 matmul
peak, and the LightningModule's step time against a plain PyTorch loop on the same model and batch.

    .venv/bin/python -m benchmarks.ar_train --config configs/ar.yaml --steps 20 [--compile]
"""

from __future__ import annotations

import argparse
import statistics
import time

import lightning as L
import torch

from benchmarks.ar_common import matmul_peak, module_from_config, random_batch, timeit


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


def plain_step_fn(module, batch, clip: float):
    opt = torch.optim.AdamW(module.net.parameters(), lr=1e-4, betas=(0.9, 0.98), weight_decay=0.0)

    def step():
        with torch.autocast("cpu", dtype=torch.bfloat16):
            loss, _ = module.loss(batch)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(module.net.parameters(), clip)
        opt.step()
        opt.zero_grad(set_to_none=True)

    return step


class _StepTimer(L.Callback):
    def __init__(self) -> None:
        self.times: list[float] = []
        self._t = 0.0

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx):
        self._t = time.perf_counter()

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx):
        self.times.append(time.perf_counter() - self._t)


def lightning_step_times(module, batch, steps: int, clip: float) -> list[float]:
    timer = _StepTimer()
    trainer = L.Trainer(
        accelerator="cpu",
        precision="bf16-mixed",
        max_steps=steps,
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        gradient_clip_val=clip,
        log_every_n_steps=20,
        limit_val_batches=0,
        callbacks=[timer],
    )
    loader = torch.utils.data.DataLoader([batch] * steps, batch_size=None)
    module.hparams.image_every_n_steps = 0
    trainer.fit(module, loader)
    return timer.times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/ar.yaml")
    parser.add_argument("--batch-size", type=int, default=0, help="0 = the config's")
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--clip", type=float, default=1.0)
    parser.add_argument("--threads", type=int, default=0, help="0 = torch's default")
    parser.add_argument("--no-lightning", action="store_true", help="skip the Lightning comparison")
    parser.add_argument(
        "--compile",
        action="store_true",
        help="torch.compile the loss's transformer (model.compile)",
    )
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)

    torch.manual_seed(0)
    module, data = module_from_config(args.config, compile=args.compile)
    bs = args.batch_size or int(data.get("batch_size", 32))
    batch = random_batch(module, bs)
    tokens = bs * (module.layout.seq_len - 1)
    print(
        f"config {args.config}: d={module.net.cfg.d_model} L={module.net.cfg.n_layers} "
        f"params {module.net.num_params() / 1e6:.2f}M (+{(module.net.num_params(True) - module.net.num_params()) / 1e6:.2f}M "
        f"embeddings), vocab {module.vocab.size}, seq {module.layout.seq_len}, batch {bs}, threads {torch.get_num_threads()}"
    )
    peak = matmul_peak(torch.bfloat16)
    peak32 = matmul_peak(torch.float32)
    print(f"matmul peak: bf16 {peak / 1e9:.1f} GFLOP/s, fp32 {peak32 / 1e9:.1f} GFLOP/s")

    if args.compile:
        t0 = time.perf_counter()
        plain_step_fn(module, batch, args.clip)()
        print(f"torch.compile: first step {time.perf_counter() - t0:.1f} s")
    plain = timeit(plain_step_fn(module, batch, args.clip), args.steps, warmup=3)
    p_med = statistics.median(plain)
    flops = train_flops(module, bs)
    print(
        f"plain loop: {p_med * 1e3:.1f} ms/step (median of {args.steps}), {tokens / p_med:,.0f} tokens/s, "
        f"{flops / p_med / 1e9:.1f} GFLOP/s = {100 * flops / p_med / peak:.1f}% of bf16 peak "
        f"(model FLOPs {flops / 1e9:.2f} G/step)"
    )

    if args.no_lightning:
        return
    light = lightning_step_times(module, batch, args.steps + 3, args.clip)[3:]
    l_med = statistics.median(light)
    print(
        f"LightningModule: {l_med * 1e3:.1f} ms/step (median of {len(light)}), "
        f"{tokens / l_med:,.0f} tokens/s; Lightning / plain = {l_med / p_med:.3f}x"
    )


if __name__ == "__main__":
    main()
