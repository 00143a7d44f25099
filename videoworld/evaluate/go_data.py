"""Data of the Go evaluation stage: test positions with their oracle labels, and arena seeds.

The first test loader streams ``<data_dir>/frames/test/`` (``frames.png`` and ``meta.json``, whose
``oracle`` holds GNU Go level 10's best move and ranked candidates, computed once by the data
recipe). The evaluation may read labels: it is not a learning stage. The second loader yields the
arena's games as seeds (one batch of ``games_per_batch`` seeds at a time).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
import webdataset as wds
from torch.utils.data import DataLoader, Dataset

from videoworld.data.datamodule import ShardDataModule


class _Seeds(Dataset):
    def __init__(self, n: int, first: int) -> None:
        self.n, self.first = n, first

    def __len__(self) -> int:
        return self.n

    def __getitem__(self, i: int) -> int:
        return self.first + i


def _collate_positions(items: list[dict]) -> dict[str, Any]:
    return {
        "frames": torch.stack([it["frames"] for it in items]),
        "meta": [it["meta"] for it in items],
        "__key__": [it["__key__"] for it in items],
    }


class GoEvalData(ShardDataModule):
    """Test positions (frame x_t, true x_{t+1}, meta with oracle labels) and arena seeds.

    Args:
        max_positions: evaluate at most this many test positions (``None``: all).
        arena_games: number of arena game seeds (0 skips the arena).
        games_per_batch: seeds per batch of the seed loader (games played in parallel).
        first_seed: the first game seed.
    """

    sources = {"frames": ("frames.png", "meta.json")}
    label_free = False
    make_target = "make data"

    def __init__(
        self,
        data_dir: Path = Path("data/go"),
        batch_size: int = 32,
        num_workers: int = 0,
        max_positions: int | None = None,
        arena_games: int = 0,
        games_per_batch: int = 8,
        first_seed: int = 1000,
        test_split: str = "test",
    ) -> None:
        super().__init__(
            data_dir=data_dir,
            batch_size=batch_size,
            num_workers=num_workers,
            shuffle_buffer=0,
            test_split=test_split,
        )
        self.max_positions, self.arena_games = max_positions, arena_games
        self.games_per_batch, self.first_seed = games_per_batch, first_seed

    def decode(self, sample: dict[str, Any]) -> dict[str, Any]:
        out = super().decode(sample)
        return {"frames": out["frames"][:2], "meta": sample["meta.json"]}

    def positions_loader(self):
        ds = self.dataset(self.hparams.test_split, train=False)
        if self.max_positions:
            ds.append(wds.slice(self.max_positions))
        return DataLoader(
            ds,
            batch_size=self.hparams.batch_size,
            collate_fn=_collate_positions,
            num_workers=self.hparams.num_workers,
        )

    def seeds_loader(self):
        return DataLoader(
            _Seeds(self.arena_games, self.first_seed),
            batch_size=self.games_per_batch,
            collate_fn=lambda seeds: np.asarray(seeds).tolist(),
        )

    def test_dataloader(self):
        loaders = [self.positions_loader()]
        if self.arena_games:
            loaders.append(self.seeds_loader())
        return loaders
