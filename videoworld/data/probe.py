"""A debugging callback that records which samples each rank saw in each training epoch.

Add it to a run (``trainer.callbacks``) to check the data path under DDP: every key of the train
split should appear exactly once per epoch across all ranks and workers. It writes
``<dirpath>/seen_rank{R}_epoch{E}.json`` (a list of keys, in order).
"""

from __future__ import annotations

import json
from pathlib import Path

import lightning as L


class SeenKeys(L.Callback):
    """Record ``batch["__key__"]`` per rank and epoch."""

    def __init__(self, dirpath: Path = Path("seen_keys")) -> None:
        self.dirpath = Path(dirpath)
        self._keys: list[str] = []

    def on_train_epoch_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self._keys = []

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx) -> None:
        self._keys.extend(batch["__key__"])

    def on_train_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self.dirpath.mkdir(parents=True, exist_ok=True)
        path = self.dirpath / f"seen_rank{trainer.global_rank}_epoch{trainer.current_epoch}.json"
        path.write_text(json.dumps(self._keys))
