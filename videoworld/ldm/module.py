"""The LDM stage as a LightningModule: losses, optimiser, evidence and export (supplement Alg. 1,
Table A.1). The network itself is :class:`videoworld.ldm.model.LatentDynamicsModel`.

Downstream stages load it with ``LDMModule.load_from_checkpoint(path, map_location="cpu")`` and
use :meth:`LDMModule.codes` (clip -> code ids), :meth:`LDMModule.ids_to_codes` (ids -> FSQ code
vectors, what the IDM consumes), :meth:`LDMModule.reconstruct` (first frame + ids -> frames),
:attr:`LDMModule.num_codes` and :attr:`LDMModule.H`.
"""

from __future__ import annotations

import json
from functools import partial
from pathlib import Path

import lightning as L
import numpy as np
import torch
import torch.nn.functional as F
from einops import rearrange
from lightning.pytorch.plugins.precision import MixedPrecision, Precision
from lightning.pytorch.utilities.enums import GradClipAlgorithmType
from torch import Tensor

from videoworld.ldm.evidence import Evidence, load_reader, plot_projection, to_uint8
from videoworld.ldm.model import LatentDynamicsModel, change_weighted_mse

EVIDENCE_JSON = "ldm_evidence.json"
FIGURE_PNG = "ldm_codes_pca.png"


def to_float(frames: Tensor) -> Tensor:
    """uint8 frames -> float in [-1, 1] (float input is taken to be in [0, 1])."""
    return frames.float() / 127.5 - 1 if frames.dtype == torch.uint8 else frames.float() * 2 - 1


def warmup_decay(step: int, warm: int, total: int, min_ratio: float) -> float:
    """Table A.1's WarmupDecayLR as a factor of the base lr: linear warm-up over ``warm`` steps,
    then linear decay to ``min_ratio`` at step ``total``."""
    if step < warm:
        return (step + 1) / warm
    done = min((step - warm) / max(total - warm, 1), 1.0)
    return min_ratio + (1 - min_ratio) * (1 - done)


def param_groups(model: LatentDynamicsModel, params: list, lr: float, table_scale: float) -> list:
    """AdamW groups: ``params`` at the base lr; the decoder's ``code_table`` (when it has one) at
    ``lr * table_scale`` without weight decay."""
    table = model.decoder.code_table
    ids = {id(p) for p in table.parameters()} if table is not None else set()
    groups = [{"params": [p for p in params if id(p) not in ids]}]
    if table is not None:
        groups.append(
            {"params": list(table.parameters()), "lr": lr * table_scale, "weight_decay": 0.0}
        )
    return groups


class LDMModule(L.LightningModule):
    """Trains the Latent Dynamics Model (supplement Alg. 1) by reconstructing clips of 1+H frames
    from the first frame's features and H FSQ codes (MSE, the paper's L2), with AdamW and a
    linear warm-up then linear decay (Table A.1's WarmupDecayLR); measures the evidence that the
    codes carry the change; exports code ids as ``codes.npy`` in ``predict``.

    Args:
        H: codes per clip (Go default 5, the paper's best; robot 9); must equal the shards' H.
        image_size: frame side in pixels; must equal the shards' image size.
        patch, channels, levels, kt, res_blocks, mid_dilations, heads, decoder_pe, temporal_cumsum,
            change_values, code_gain, code_batchnorm, change_reference, change_only, value_pe,
            first_frame_skip, code_map, fsq_batchnorm, code_table: the network, see
            :class:`~videoworld.ldm.model.LatentDynamicsModel` (the last twelve are
            deviations from Alg. 1, off by default; ``docs/ARCHITECTURE.md`` says why).
        code_table_lr_scale: the learning rate of ``code_table`` relative to ``lr`` (its rows
            are updated only in the steps whose batch uses their code id), without weight decay.
        fused_adamw: torch's fused AdamW kernel (same update; on the 2-core CPU it steps the
            17.4M weights of the Go default with its ``code_table`` in 28 ms instead of 421 ms).
        l1_weight: weight of an extra L1 term (the release adds L1 + LPIPS + GAN; 0 = the
            paper's MSE only; LPIPS and GAN are not implemented: no downloadable weights here).
        change_weight: > 0 weights the MSE towards pixels that differ from the first frame
            (:func:`~videoworld.ldm.model.change_weighted_mse`); 0 = the paper's plain MSE.
        lr, weight_decay, betas: AdamW (Table A.1: 5.4e-5, 0.01, (0.5, 0.9)).
        warmup_steps: linear warm-up from 0; then linear decay to ``min_lr_ratio * lr`` at the
            trainer's last step.
        min_lr_ratio: floor of the decay.
        board_reader: ``"module:function"`` reading a board off a frame (Go), or null (robot).
        evidence_points: code vectors kept for the PCA figure and the embedding projector.
        image_clips: clips shown as true/reconstructed strips in TensorBoard.
    """

    def __init__(
        self,
        H: int = 5,
        image_size: int = 64,
        patch: int = 4,
        channels: list[int] = (32,),
        levels: list[int] = (8, 5, 5, 5),
        kt: int = 3,
        res_blocks: int = 1,
        mid_dilations: list[int] = (1, 2),
        heads: int = 4,
        decoder_pe: bool = True,
        temporal_cumsum: bool = True,
        change_values: bool = False,
        code_gain: float = 0.0,
        code_batchnorm: bool = False,
        change_reference: str = "first",
        change_only: bool = False,
        value_pe: bool = False,
        first_frame_skip: bool = False,
        code_map: bool = False,
        fsq_batchnorm: bool = False,
        code_table: bool = False,
        code_table_lr_scale: float = 1.0,
        fused_adamw: bool = False,
        l1_weight: float = 0.0,
        change_weight: float = 0.0,
        lr: float = 2e-3,
        weight_decay: float = 0.01,
        betas: tuple[float, float] = (0.9, 0.99),
        warmup_steps: int = 100,
        min_lr_ratio: float = 0.05,
        board_reader: str | None = "videoworld.go.render:read_board",
        evidence_points: int = 2000,
        image_clips: int = 4,
    ) -> None:
        super().__init__()
        self.save_hyperparameters()
        self.model = LatentDynamicsModel(
            H=H,
            image_size=image_size,
            patch=patch,
            channels=tuple(channels),
            levels=tuple(levels),
            kt=kt,
            res_blocks=res_blocks,
            mid_dilations=tuple(mid_dilations),
            heads=heads,
            decoder_pe=decoder_pe,
            temporal_cumsum=temporal_cumsum,
            change_values=change_values,
            code_gain=code_gain,
            code_batchnorm=code_batchnorm,
            change_reference=change_reference,
            change_only=change_only,
            value_pe=value_pe,
            first_frame_skip=first_frame_skip,
            code_map=code_map,
            fsq_batchnorm=fsq_batchnorm,
            code_table=code_table,
        )
        self._evidence: Evidence | None = None

    # -- public API for downstream stages --------------------------------------------------------
    @property
    def H(self) -> int:
        return self.model.H

    @property
    def num_codes(self) -> int:
        return self.model.num_codes

    @property
    def code_dim(self) -> int:
        """Length of an FSQ code vector (``len(levels)``)."""
        return len(self.hparams.levels)

    @property
    def codes_dtype(self) -> np.dtype:
        """dtype of exported ``codes.npy``: int16, or uint16 when the codebook exceeds int16."""
        return np.dtype(np.int16 if self.num_codes <= 1 << 15 else np.uint16)

    @torch.no_grad()
    def codes(self, frames: Tensor) -> Tensor:
        """Clips uint8 [B, 1+H, 3, S, S] -> code ids [B, H] long (z^h sees frames 0..h only).

        In fp32 also under autocast: the exported codes (``predict`` runs under the fit's
        precision) then equal those that the eval's video-only agent computes without autocast
        (a bf16 encoder flips 1.2% of the ids, session 22)."""
        self._check_frames(frames)
        with torch.autocast(self.device.type, enabled=False):
            z, _ = self.model.encode(to_float(frames).to(self.device))
            return self.model.quantize(z)[1]

    def ids_to_codes(self, ids: Tensor) -> Tensor:
        """Code ids [B, H] -> FSQ code vectors [B, H, len(levels)] in [-1, 1]."""
        return self.model.ids_to_codes(ids.to(self.device))

    @torch.no_grad()
    def reconstruct(self, first_frame: Tensor, ids: Tensor) -> Tensor:
        """The decoder from a first frame uint8 [B, 3, S, S] and code ids [B, h <= H] -> frames
        uint8 [B, 1+h, 3, S, S] (frame 0 reconstructed too)."""
        x = to_float(first_frame).to(self.device)[:, None]
        first_f = self.model.encoder(rearrange(x, "b t c y x -> b c t y x"))[:, :, 0]
        ids = ids.to(self.device)
        return to_uint8(self.model.decode(self.model.ids_to_z(ids), first_f, x[:, 0], ids))

    def _check_frames(self, frames: Tensor) -> None:
        if frames.ndim != 5 or frames.shape[2] != 3 or frames.shape[-1] != self.hparams.image_size:
            raise ValueError(
                f"LDM expects clips [B, 1+H, 3, {self.hparams.image_size}, "
                f"{self.hparams.image_size}], got {tuple(frames.shape)}"
            )
        if frames.shape[1] > 1 + self.H:
            raise ValueError(
                f"LDM got clips of {frames.shape[1]} frames; it was trained on 1+H = {1 + self.H}"
            )

    # -- training --------------------------------------------------------------------------------
    def setup(self, stage: str) -> None:
        dm = getattr(self.trainer, "datamodule", None) if self._trainer is not None else None
        if dm is not None and hasattr(dm, "check_clip"):
            split = {
                "fit": dm.hparams.train_split,
                "validate": dm.hparams.val_split,
                "test": dm.hparams.test_split,
                "predict": dm.hparams.predict_split,
            }[stage]
            dm.check_clip(self.H, self.hparams.image_size, split)

    def loss(self, frames: Tensor) -> tuple[Tensor, dict[str, Tensor], Tensor, Tensor]:
        x = to_float(frames)
        recon, _, ids = self.model(x)
        recon = recon.float()
        mse = F.mse_loss(recon, x)
        loss = (
            change_weighted_mse(recon, x, self.hparams.change_weight)
            if self.hparams.change_weight
            else mse
        )
        if self.hparams.l1_weight:
            loss = loss + self.hparams.l1_weight * F.l1_loss(recon, x)
        logs = {"loss": loss, "mse": mse, "mse_future": F.mse_loss(recon[:, 1:], x[:, 1:])}
        return loss, logs, recon, ids

    def training_step(self, batch: dict, batch_idx: int) -> Tensor:
        loss, logs, _, _ = self.loss(batch["frames"])
        self.log_dict({f"train/{k}": v for k, v in logs.items()}, prog_bar=False)
        self.log("train/lr", self.optimizers().param_groups[0]["lr"])
        return loss

    def configure_gradient_clipping(
        self,
        optimizer: torch.optim.Optimizer,
        gradient_clip_val: float | None = None,
        gradient_clip_algorithm: str | None = None,
    ) -> None:
        """Lightning's mixed-precision plugin refuses to clip for a fused optimizer, which unscales
        a loss scaler's gradients inside its step. bf16-mixed has no scaler, so the gradients are
        already the true ones: clip them as the fp32 plugin does. With a scaler (16-mixed) the
        refusal stands (set ``fused_adamw: false`` there), as do other plugins' own rules (FSDP)."""
        plugin = self.trainer.precision_plugin
        if gradient_clip_val and type(plugin) is MixedPrecision and plugin.scaler is None:
            Precision.clip_gradients(
                plugin,
                optimizer,
                gradient_clip_val,
                GradClipAlgorithmType(gradient_clip_algorithm or "norm"),
            )
            return
        super().configure_gradient_clipping(optimizer, gradient_clip_val, gradient_clip_algorithm)

    def configure_optimizers(self):
        hp = self.hparams
        groups = param_groups(self.model, list(self.parameters()), hp.lr, hp.code_table_lr_scale)
        opt = torch.optim.AdamW(
            groups,
            lr=hp.lr,
            weight_decay=hp.weight_decay,
            betas=tuple(hp.betas),
            fused=hp.fused_adamw or None,
        )
        total = (
            max(int(self.trainer.estimated_stepping_batches), 1) if self._trainer is not None else 1
        )
        warm = min(hp.warmup_steps, max(total - 1, 0))

        sched = torch.optim.lr_scheduler.LambdaLR(
            opt, partial(warmup_decay, warm=warm, total=total, min_ratio=hp.min_lr_ratio)
        )
        return {"optimizer": opt, "lr_scheduler": {"scheduler": sched, "interval": "step"}}

    # -- evidence --------------------------------------------------------------------------------
    def on_validation_epoch_start(self) -> None:
        reader = load_reader(self.hparams.board_reader)
        self._evidence = Evidence(self.H, self.num_codes, reader, self.hparams.evidence_points)

    def validation_step(self, batch: dict, batch_idx: int) -> None:
        frames = batch["frames"]
        loss, logs, recon, ids = self.loss(frames)
        self.log_dict({f"val/{k}": v for k, v in logs.items()}, batch_size=len(frames))
        self._evidence.update(frames, recon, ids, self.model.ids_to_codes(ids))
        if batch_idx == 0 and self.hparams.image_clips:
            self._log_strip(frames[: self.hparams.image_clips], recon[: self.hparams.image_clips])

    def on_validation_epoch_end(self) -> None:
        if self.trainer.sanity_checking or self._evidence is None or not self._evidence.clips:
            return
        summary = {
            "global_step": int(self.global_step),
            "split": self._split_name(),
            **self._evidence.summary(),
        }
        scalars = {
            "val/mse_ratio": summary["mse_ratio"],
            "val/copy_first_frame_mse": summary["copy_first_frame_mse"],
            "val/future_mse_eval": summary["future_mse"],
        }
        for h, n in enumerate(summary["code_usage"]["distinct_per_step"], 1):
            scalars[f"val/codes_used_h{h}"] = float(n)
        if "next_board" in summary:
            scalars["val/next_board_acc"] = summary["next_board"]["accuracy"]
        self.log_dict(scalars)
        out = self._run_dir()
        if out is not None and self.trainer.is_global_zero:
            out.mkdir(parents=True, exist_ok=True)
            summary["figure"] = self._write_projection(out)
            (out / EVIDENCE_JSON).write_text(json.dumps(summary, indent=1))
        self._evidence = None

    def _split_name(self) -> str:
        dm = getattr(self.trainer, "datamodule", None)
        return (
            getattr(getattr(dm, "hparams", None), "val_split", "val") if dm is not None else "val"
        )

    def _run_dir(self) -> Path | None:
        log_dir = self.trainer.log_dir if self.trainer.loggers else None
        return Path(log_dir or self.trainer.default_root_dir)

    def _write_projection(self, out: Path) -> str:
        xy, vectors, labels = self._evidence.projection()
        _, meaning = self._evidence.point_labels()
        plot_projection(
            xy, labels, f"LDM codes per step h (PCA), colour: {meaning}", str(out / FIGURE_PNG)
        )
        tb = self._tensorboard()
        if tb is not None:
            H, n = vectors.shape[:2]
            meta = [[str(h + 1), labels[i]] for h in range(H) for i in range(n)]
            tb.add_embedding(
                torch.from_numpy(rearrange(vectors, "h n d -> (h n) d")),
                metadata=meta,
                metadata_header=["step", "class"],
                tag="ldm_codes",
                global_step=self.global_step,
            )
            import matplotlib.image as mpimg

            img = torch.from_numpy(mpimg.imread(out / FIGURE_PNG)[..., :3].copy())
            tb.add_image("val/codes_pca", img, self.global_step, dataformats="HWC")
        return FIGURE_PNG

    def _tensorboard(self):
        exp = getattr(self.logger, "experiment", None) if self.logger is not None else None
        return exp if hasattr(exp, "add_embedding") else None

    def _log_strip(self, frames: Tensor, recon: Tensor) -> None:
        tb = self._tensorboard()
        if tb is None:
            return
        rows = torch.stack([frames, to_uint8(recon)], 1)  # [n, 2, T, 3, S, S]
        grid = rearrange(rows, "n r t c y x -> c (n r y) (t x)")
        tb.add_image("val/true_vs_reconstruction", grid, self.global_step)

    # -- export ----------------------------------------------------------------------------------
    def predict_step(
        self, batch: dict, batch_idx: int, dataloader_idx: int = 0
    ) -> dict[str, np.ndarray]:
        ids = self.codes(batch["frames"])
        return {"codes.npy": ids.cpu().numpy().astype(self.codes_dtype)}

    def on_load_checkpoint(self, checkpoint: dict) -> None:
        self._evidence = None
