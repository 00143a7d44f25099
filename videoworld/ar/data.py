"""Data for the AR transformer: frame token ids and LDM code ids, zipped by key (label-free).

Reads ``<data_dir>/tokens/<split>/`` (``tokens.npy`` uint16 [1+H, h, w]) and, unless
``ldm: none``, ``<data_dir>/codes/<split>/`` (``codes.npy`` int16 [H]), both mirroring the frames
dataset (docs/ARCHITECTURE.md). Batches: ``tokens`` int64 [B, 1+H, h, w], ``codes`` int64 [B, H].
Which Go positions are trained on (Black to move, as the release) is the frames recipe's choice
(``data_recipes.go_shards --colour``), so this module reads every clip.
"""

from __future__ import annotations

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
        ldm: str = "codes",
        **kwargs: Any,
    ) -> None:
        if ldm not in LDM_MODES:
            raise ValueError(f"data ldm={ldm!r} is not known: use one of {LDM_MODES}")
        self.ldm = ldm
        self.sources = {"tokens": ("tokens.npy",)}
        if ldm == "codes":
            self.sources["codes"] = ("codes.npy",)
        super().__init__(**kwargs)

    def decode(self, sample: dict[str, Any]) -> dict[str, Any]:
        out = {"tokens": torch.from_numpy(sample["tokens.npy"].astype(np.int64))}
        if "codes.npy" in sample:
            out["codes"] = torch.from_numpy(sample["codes.npy"].astype(np.int64))
        return out
