"""Data for the frame tokenizer: single frames for fit/validate/test, whole clips for export.

Reads only ``frames.png`` of ``<data_dir>/frames/<split>/`` (label-free, docs/ARCHITECTURE.md).
Samples stay clips in the WebDataset pipeline, so the base module's epoch and DDP bookkeeping
(counted in clips) holds; the train/val/test loaders then flatten each batch of ``B`` clips of
``1+H`` frames into frames. ``frames_per_clip: k`` keeps the first ``k`` frames of each clip (None:
all). Clips of one game overlap (Go clips start every second ply, so frames 0 and 1 of all clips
already hold nearly every position once: ``frames_per_clip: 2`` dedupes them). The predict
loader keeps whole clips for export.

``go_symmetry: true`` applies one random symmetry of the board (dihedral group D4, from
:mod:`videoworld.go.augment`) to each training clip: an 8x larger set of board images, from
pixels alone (no labels).
"""

from __future__ import annotations

import random
from typing import Any

import numpy as np
import torch
import webdataset as wds
from einops import rearrange

from videoworld.data.datamodule import ShardDataModule


def flatten_clips(batch: dict[str, Any], keep: int | None = None) -> dict[str, Any]:
    """Batch of clips ``frames [B, T, 3, S, S]`` -> batch of frames ``[B*T', 3, S, S]``.

    ``__key__`` / ``__shard__`` / ``__index__`` are repeated per frame and ``__frame__`` (the
    frame's position in its clip) is added. ``keep`` keeps the first ``keep`` frames of each clip.
    """
    frames = batch["frames"]
    if keep is not None:
        frames = frames[:, :keep]
    t = frames.shape[1]
    out = {"frames": rearrange(frames, "b t c h w -> (b t) c h w")}
    for name in ("__key__", "__shard__"):
        if name in batch:
            out[name] = [v for v in batch[name] for _ in range(t)]
    if "__index__" in batch:
        out["__index__"] = batch["__index__"].repeat_interleave(t)
    out["__frame__"] = frames.new_tensor(list(range(t)) * frames.shape[0]).long()
    return out


class TokenizerData(ShardDataModule):
    """Frames of a domain's clips for the tokenizer (paper Sec. 3.1: frames only, no labels).

    ``batch_size`` counts clips; a training batch holds ``batch_size * frames_per_clip`` frames
    (``batch_size * (1+H)`` when it is None). Predict batches are clips ``frames [B, 1+H, 3, S,
    S]`` (the export writes one ``tokens.npy`` per clip).
    """

    sources = {"frames": ("frames.png",)}
    label_free = True
    make_target = "make data"

    def __init__(
        self,
        frames_per_clip: int | None = None,
        go_symmetry: bool = False,
        **kwargs: Any,
    ) -> None:
        super().__init__(**kwargs)
        if frames_per_clip is not None and frames_per_clip < 1:
            raise ValueError(f"frames_per_clip must be >= 1 or null (all), got {frames_per_clip}")
        self.frames_per_clip = frames_per_clip
        self._rng: random.Random | None = None

    def dataset(self, split: str, train: bool) -> wds.DataPipeline:
        pipeline = super().dataset(split, train)
        if train and self.hparams.go_symmetry:
            pipeline.append(wds.map(self._random_symmetry))
        return pipeline

    def _random_symmetry(self, sample: dict[str, Any]) -> dict[str, Any]:
        from videoworld.go.augment import NUM_SYMMETRIES, symmetry_frames

        if self._rng is None:  # one stream per worker process
            info = torch.utils.data.get_worker_info()
            self._rng = random.Random(self.hparams.seed * 1000 + (info.id if info else 0))
        k = self._rng.randrange(NUM_SYMMETRIES)
        if k:
            stack = sample["frames"].permute(0, 2, 3, 1).numpy()  # [T, S, S, 3]
            out = symmetry_frames(stack, k)
            sample["frames"] = torch.from_numpy(np.ascontiguousarray(out)).permute(0, 3, 1, 2)
        return sample

    def _frames(self, loader):
        return loader.map(lambda batch: flatten_clips(batch, self.frames_per_clip))

    def train_dataloader(self):
        return self._frames(super().train_dataloader())

    def val_dataloader(self):
        return self._frames(super().val_dataloader())

    def test_dataloader(self):
        return self._frames(super().test_dataloader())
