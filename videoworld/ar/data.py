"""Data for the AR transformer: frame token ids and LDM code ids, zipped by key (label-free).

Reads ``<data_dir>/tokens/<split>/`` (``tokens.npy`` uint16 [1+H, h, w]) and, unless
``ldm: none``, ``<data_dir>/codes/<split>/`` (``codes.npy`` int16 [H]), both mirroring the frames
dataset (docs/ARCHITECTURE.md). Batches: ``tokens`` int64 [B, 1+H, h, w], ``codes`` int64 [B, H].
Which Go positions are trained on (Black to move, as the release) is the frames recipe's choice
(``data_recipes.go_shards --colour``), so this module reads every clip.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from videoworld.data.datamodule import ShardDataModule

LDM_MODES = ("codes", "none")


class ARData(ShardDataModule):
    """Token (and code) shards for the AR transformer (label-free: ids computed from pixels only).

    Args:
        ldm: ``codes`` reads the LDM codes too; ``none`` reads tokens only (video-only baseline).
        Other arguments: those of :class:`~videoworld.data.datamodule.ShardDataModule`.
    """

    make_target = "make tokenizer ldm"

    def __init__(
        self,
        data_dir: Path = Path("data/go"),
        batch_size: int = 32,
        num_workers: int = 0,
        shuffle_buffer: int = 1000,
        resampled: bool = False,
        epoch_samples: int | None = None,
        train_split: str = "train",
        val_split: str = "val",
        test_split: str = "test",
        predict_split: str = "val",
        seed: int = 0,
        ldm: str = "codes",
    ) -> None:
        if ldm not in LDM_MODES:
            raise ValueError(f"data ldm={ldm!r} is not known: use one of {LDM_MODES}")
        self.ldm = ldm
        self.sources = {"tokens": ("tokens.npy",)}
        if ldm == "codes":
            self.sources["codes"] = ("codes.npy",)
        super().__init__(
            data_dir=data_dir,
            batch_size=batch_size,
            num_workers=num_workers,
            shuffle_buffer=shuffle_buffer,
            resampled=resampled,
            epoch_samples=epoch_samples,
            train_split=train_split,
            val_split=val_split,
            test_split=test_split,
            predict_split=predict_split,
            seed=seed,
        )

    def decode(self, sample: dict[str, Any]) -> dict[str, Any]:
        out = {"tokens": torch.from_numpy(sample["tokens.npy"].astype(np.int64))}
        if "codes.npy" in sample:
            out["codes"] = torch.from_numpy(sample["codes.npy"].astype(np.int64))
        return out
