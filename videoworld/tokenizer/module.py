"""LightningModule of the frame tokenizer: losses, optimiser, TensorBoard logging, quality JSON.

Training minimises a pixel reconstruction loss (L1 or L2) of :class:`FrameTokenizer`, optionally
plus VQGAN's adversarial hinge term from a patch discriminator with the adaptive weight
``||grad_last(rec)|| / ||grad_last(gan)||`` (Esser et al. 2021, eq. 7). No perceptual term: it
would need downloaded weights. Generator and discriminator share one optimiser: the generator's
GAN term is computed with the discriminator frozen and the discriminator's hinge loss on detached
reconstructions, so one backward pass gives each network only its own gradients and
``trainer.global_step`` still counts batches.

Validation, test and export encode in float32 whatever the trainer precision, so token ids never
depend on bf16 rounding. After each validation (and test) epoch the module writes
``tokenizer_quality.json`` (``tokenizer_quality_test.json``) into the run folder with PSNR, SSIM,
codebook usage and perplexity and, for Go, board-reading agreement (see :mod:`.quality`).

Downstream API: :meth:`encode`, :meth:`decode`, :attr:`codebook_size`, :attr:`grid`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Literal

import lightning as L
import numpy as np
import torch
import torch.nn.functional as F
from einops import rearrange
from torch import Tensor
from torchmetrics.functional.image import peak_signal_noise_ratio
from torchmetrics.image import PeakSignalNoiseRatio, StructuralSimilarityIndexMeasure

from videoworld.tokenizer.model import FrameTokenizer, PatchDiscriminator, TokenizerConfig
from videoworld.tokenizer.quality import QUALITY_BAR, BoardAgreement, codebook_stats, load_reader

QUALITY_FILE = {"val": "tokenizer_quality.json", "test": "tokenizer_quality_test.json"}


def to_unit(frames: Tensor) -> Tensor:
    """uint8 frames (0..255) or float frames in [0, 1] -> float32 in [0, 1]."""
    if frames.dtype == torch.uint8:
        return frames.float() / 255.0
    return frames.float()


class TokenizerModule(L.LightningModule):
    """Trains and serves the frozen frame tokenizer of VideoWorld (paper Sec. 3.1, step 1).

    Network: ``image_size``, ``grid``, ``levels``, ``channels``, ``channel_mult``,
    ``num_res_blocks``, ``norm_groups`` (see :class:`TokenizerConfig`). Loss: ``recon_loss``
    (``l1`` or ``l2``), plus ``hard_weight`` times the mean error of each frame's worst
    ``hard_fraction`` of pixels (0 turns it off: small objects, such as the robot scene's
    blocks, cover under 1% of a frame, and a plain mean lets the decoder paint them over with
    the table), ``adv_weight`` (0 turns the GAN term off), ``adv_start_step``,
    ``disc_channels``, ``disc_layers``. Optimiser: AdamW ``lr``, ``weight_decay``, ``betas``,
    linear warm-up for ``warmup_steps`` then cosine decay to ``min_lr_ratio * lr`` at
    ``max_steps``. Logging: an image grid of ``num_images`` originals over their reconstructions
    every ``image_every_n_steps`` steps; ``board_reader`` (``"module:function"`` or None) reads a
    Go board from an RGB frame for the board-agreement metric.
    """

    def __init__(
        self,
        image_size: int = 64,
        grid: int = 8,
        levels: list[int] = [8, 6, 5],  # noqa: B006  (jsonargparse needs a literal default)
        channels: int = 32,
        channel_mult: list[int] = [1, 2, 2],  # noqa: B006
        num_res_blocks: int = 1,
        norm_groups: int = 8,
        recon_loss: Literal["l1", "l2"] = "l1",
        hard_weight: float = 0.0,
        hard_fraction: float = 0.02,
        adv_weight: float = 0.0,
        adv_start_step: int = 0,
        disc_channels: int = 32,
        disc_layers: int = 3,
        lr: float = 1e-3,
        weight_decay: float = 0.0,
        betas: tuple[float, float] = (0.9, 0.99),
        warmup_steps: int = 100,
        min_lr_ratio: float = 0.05,
        image_every_n_steps: int = 200,
        num_images: int = 8,
        board_reader: str | None = "videoworld.go.render:read_board",
    ) -> None:
        super().__init__()
        if hard_weight < 0 or not 0.0 < hard_fraction <= 1.0:
            raise ValueError(
                f"need hard_weight >= 0 and 0 < hard_fraction <= 1, got {hard_weight}, "
                f"{hard_fraction}"
            )
        self.save_hyperparameters()
        self.cfg = TokenizerConfig(
            image_size=image_size, grid=grid, levels=list(levels), channels=channels,
            channel_mult=list(channel_mult), num_res_blocks=num_res_blocks, norm_groups=norm_groups,
        )  # fmt: skip
        self.net = FrameTokenizer(self.cfg)
        self.disc = PatchDiscriminator(disc_channels, disc_layers) if adv_weight > 0 else None
        self.psnr = PeakSignalNoiseRatio(data_range=1.0)
        self.ssim = StructuralSimilarityIndexMeasure(data_range=1.0)
        self._eval_counts: Tensor | None = None
        self._boards = BoardAgreement()
        self._clip_len: int | None = None  # 1+H of the clips seen by predict (for the manifest)

    # -- public API for downstream stages ------------------------------------------------------
    @property
    def codebook_size(self) -> int:
        """Number of token ids, ``prod(levels)``."""
        return self.net.codebook_size

    @property
    def grid(self) -> tuple[int, int]:
        """Token grid ``(h, w)`` of one frame."""
        return (self.cfg.grid, self.cfg.grid)

    @torch.no_grad()
    def encode(self, frames: Tensor) -> Tensor:
        """Frames ``[N, 3, S, S]`` (uint8, or float in [0, 1]) -> token ids ``[N, h, w]`` (long)."""
        with torch.autocast(device_type=frames.device.type, enabled=False):
            return self.net.encode(to_unit(frames.to(self.device)) * 2 - 1)

    @torch.no_grad()
    def decode(self, ids: Tensor) -> Tensor:
        """Token ids ``[N, h, w]`` -> frames ``[N, 3, S, S]``, float in [0, 1]."""
        with torch.autocast(device_type=self.device.type, enabled=False):
            return ((self.net.decode(ids.to(self.device)) + 1) / 2).clamp(0, 1)

    # -- training ------------------------------------------------------------------------------
    def _recon(self, rec: Tensor, x: Tensor) -> Tensor:
        """Mean pixel loss, plus ``hard_weight`` x the mean over each frame's worst pixels."""
        diff = rec.float() - x
        err = diff.abs() if self.hparams.recon_loss == "l1" else diff**2
        loss = err.mean()
        if self.hparams.hard_weight > 0:
            per_pixel = rearrange(err.mean(1), "n h w -> n (h w)")
            k = max(1, round(self.hparams.hard_fraction * per_pixel.shape[1]))
            loss = loss + self.hparams.hard_weight * per_pixel.topk(k, dim=1).values.mean()
        return loss

    def _adaptive_weight(self, rec_loss: Tensor, gan_loss: Tensor) -> Tensor:
        last = self.net.decoder.last_layer
        g_rec = torch.autograd.grad(rec_loss, last, retain_graph=True)[0]
        g_gan = torch.autograd.grad(gan_loss, last, retain_graph=True)[0]
        return (g_rec.norm() / (g_gan.norm() + 1e-4)).clamp(0.0, 1e4).detach()

    def training_step(self, batch: dict[str, Any], batch_idx: int) -> Tensor:
        x = self._frames(batch) * 2 - 1
        rec, _, ids = self.net(x)
        rec_loss = self._recon(rec, x)
        loss = rec_loss
        logs = {"train/rec_loss": rec_loss}
        if self.disc is not None and self.global_step >= self.hparams.adv_start_step:
            self.disc.requires_grad_(False)
            gan_loss = -self.disc(rec).float().mean()
            self.disc.requires_grad_(True)
            weight = self.hparams.adv_weight * self._adaptive_weight(rec_loss, gan_loss)
            real = self.disc(x).float()
            fake = self.disc(rec.detach()).float()
            disc_loss = 0.5 * (F.relu(1 - real).mean() + F.relu(1 + fake).mean())
            loss = loss + weight * gan_loss + disc_loss
            logs.update({"train/gan_loss": gan_loss, "train/gan_weight": weight,
                         "train/disc_loss": disc_loss})  # fmt: skip
        usage, perplexity = codebook_stats(
            torch.bincount(ids.flatten(), minlength=self.codebook_size)
        )
        unit_rec = ((rec.detach().float() + 1) / 2).clamp(0, 1)
        logs.update({
            "train/loss": loss,
            "train/psnr": peak_signal_noise_ratio(unit_rec, (x + 1) / 2, data_range=1.0),
            "train/batch_usage": usage,
            "train/batch_perplexity": perplexity,
        })  # fmt: skip
        self.log_dict(logs, prog_bar=False)
        self.log("loss", rec_loss, prog_bar=True, logger=False)
        every = self.hparams.image_every_n_steps
        if every and self.global_step % every == 0:
            self._log_images("train/reconstructions", (x + 1) / 2, unit_rec)
        return loss

    def configure_optimizers(self):
        hp = self.hparams
        groups = [{"params": self.net.parameters()}]
        if self.disc is not None:
            groups.append({"params": self.disc.parameters()})
        opt = torch.optim.AdamW(
            groups, lr=hp.lr, betas=tuple(hp.betas), weight_decay=hp.weight_decay
        )
        total = max(int(self.trainer.estimated_stepping_batches), 1) if self.trainer else 1

        def schedule(step: int) -> float:
            if step < hp.warmup_steps:
                return (step + 1) / hp.warmup_steps
            progress = min((step - hp.warmup_steps) / max(total - hp.warmup_steps, 1), 1.0)
            return hp.min_lr_ratio + (1 - hp.min_lr_ratio) * 0.5 * (
                1 + math.cos(math.pi * progress)
            )

        sched = torch.optim.lr_scheduler.LambdaLR(opt, schedule)
        return {"optimizer": opt, "lr_scheduler": {"scheduler": sched, "interval": "step"}}

    # -- evaluation ----------------------------------------------------------------------------
    def _frames(self, batch: dict[str, Any]) -> Tensor:
        frames = batch["frames"]
        if frames.ndim == 5:  # a batch of clips: flatten to frames
            frames = rearrange(frames, "b t c h w -> (b t) c h w")
        return to_unit(frames)

    def on_validation_epoch_start(self) -> None:
        self._start_eval()

    def on_test_epoch_start(self) -> None:
        self._start_eval()

    def _start_eval(self) -> None:
        self._eval_counts = torch.zeros(self.codebook_size, dtype=torch.long, device=self.device)
        self._boards = BoardAgreement(load_reader(self.hparams.board_reader))
        self.psnr.reset()
        self.ssim.reset()

    def validation_step(self, batch: dict[str, Any], batch_idx: int) -> None:
        self._eval_step(batch, batch_idx, "val")

    def test_step(self, batch: dict[str, Any], batch_idx: int) -> None:
        self._eval_step(batch, batch_idx, "test")

    def _eval_step(self, batch: dict[str, Any], batch_idx: int, stage: str) -> None:
        with torch.autocast(device_type=self.device.type, enabled=False):
            unit = self._frames(batch)
            ids = self.net.encode(unit * 2 - 1)
            rec = ((self.net.decode(ids) + 1) / 2).clamp(0, 1)
        self.log(f"{stage}/loss", self._recon(rec * 2 - 1, unit * 2 - 1), batch_size=len(unit))
        self.psnr.update(rec, unit)
        self.ssim.update(rec.double(), unit.double())  # float64: no cancellation above 1
        self._eval_counts += torch.bincount(ids.flatten(), minlength=self.codebook_size)
        self._boards.update(unit, rec)
        if batch_idx == 0:
            self._log_images(f"{stage}/reconstructions", unit, rec)

    def on_validation_epoch_end(self) -> None:
        self._end_eval("val")

    def on_test_epoch_end(self) -> None:
        self._end_eval("test")

    def _end_eval(self, stage: str) -> None:
        counts = self.trainer.strategy.reduce(self._eval_counts, reduce_op="sum")
        usage, perplexity = codebook_stats(counts)
        psnr, ssim = float(self.psnr.compute()), float(self.ssim.compute())
        boards = self._boards.result(self.trainer.strategy)
        self.log_dict({f"{stage}/psnr": psnr, f"{stage}/ssim": ssim, f"{stage}/usage": usage,
                       f"{stage}/perplexity": perplexity}, sync_dist=False)  # fmt: skip
        if boards is not None:
            self.log(f"{stage}/board_accuracy", boards["board_accuracy"])
            self.log(f"{stage}/intersection_accuracy", boards["intersection_accuracy"])
        if self.trainer.sanity_checking or not self.trainer.is_global_zero:
            return
        report = {
            "split": stage,
            "step": int(self.global_step),
            "checkpoint": str(self.trainer.ckpt_path) if self.trainer.ckpt_path else None,
            "frames": int(counts.sum()) // (self.cfg.grid**2),
            "grid": list(self.grid),
            "levels": list(self.cfg.levels),
            "codebook_size": self.codebook_size,
            "psnr": psnr,
            "ssim": ssim,
            "codebook_usage": float(usage),
            "codes_used": int((counts > 0).sum()),
            "perplexity": float(perplexity),
            "go": boards,
        }
        report["passes"] = self._passes(report)
        out = Path(self.trainer.log_dir or self.trainer.default_root_dir) / QUALITY_FILE[stage]
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(report, indent=1))

    @staticmethod
    def _passes(report: dict) -> dict:
        bar = QUALITY_BAR
        out = {"codebook_usage": report["codebook_usage"] >= bar["codebook_usage"],
               "psnr_robot": report["psnr"] >= bar["psnr_robot"]}  # fmt: skip
        if report["go"] is not None:
            out["go_boards"] = report["go"]["board_accuracy"] >= bar["go_board_accuracy"]
            out["go_intersections"] = (
                report["go"]["intersection_accuracy"] >= bar["go_intersection_accuracy"]
            )
        return out

    # -- export --------------------------------------------------------------------------------
    def predict_step(self, batch: dict[str, Any], batch_idx: int) -> dict[str, np.ndarray]:
        """Clips ``frames [B, 1+H, 3, S, S]`` -> ``{"tokens.npy": uint16 [B, 1+H, h, w]}``."""
        if self.codebook_size > np.iinfo(np.uint16).max + 1:
            raise ValueError(
                f"codebook of {self.codebook_size} ids does not fit tokens.npy (uint16)"
            )
        frames = batch["frames"]
        if frames.ndim != 5:
            raise ValueError(f"predict needs clips [B, 1+H, 3, S, S], got {tuple(frames.shape)}")
        self._clip_len = int(frames.shape[1])
        flat = rearrange(frames, "b t c h w -> (b t) c h w")
        # clips of one game overlap: encode each distinct frame once (same ids, ~3x less work)
        unique, inverse = torch.unique(flat.flatten(1), dim=0, return_inverse=True)
        ids = self.encode(unique.view(-1, *flat.shape[1:]))[inverse]
        ids = rearrange(ids, "(b t) h w -> b t h w", b=frames.shape[0])
        return {"tokens.npy": ids.cpu().numpy().astype(np.uint16)}

    def on_predict_end(self) -> None:
        """Add what the token ids mean to each export manifest (after the writer closed it)."""
        from videoworld.data.export import MirrorShardWriter

        dm = self.trainer.datamodule
        if not self.trainer.is_global_zero or dm is None:
            return
        for cb in self.trainer.callbacks:
            if isinstance(cb, MirrorShardWriter) and cb.output == "tokens":
                path = dm.split_dir(cb.output, dm.hparams.predict_split) / "manifest.json"
                if path.is_file():
                    manifest = json.loads(path.read_text())
                    manifest.update(
                        shapes={"tokens.npy": [self._clip_len, *self.grid]},
                        dtypes={"tokens.npy": "uint16"},
                        codebook_size=self.codebook_size,
                        levels=list(self.cfg.levels),
                        grid=list(self.grid),
                        image_size=self.cfg.image_size,
                    )
                    path.write_text(json.dumps(manifest, indent=1))

    # -- logging -------------------------------------------------------------------------------
    def _log_images(self, tag: str, original: Tensor, recon: Tensor) -> None:
        experiment = getattr(self.logger, "experiment", None)
        if experiment is None or not hasattr(experiment, "add_image"):
            return
        k = min(self.hparams.num_images, len(original))
        pair = torch.stack([original[:k].float(), recon[:k].float()]).clamp(0, 1)
        grid = rearrange(pair, "r k c h w -> c (r h) (k w)")
        experiment.add_image(tag, grid.cpu(), self.global_step)
