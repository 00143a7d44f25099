"""Export step shared by the tokenizer and the LDM: predictions -> a mirrored shard set.

:class:`MirrorShardWriter` is a Lightning prediction-writer callback. ``predict_step`` returns a
dict ``{member_name: array [B, ...]}``; the callback matches each row to its source sample
through the batch's ``__shard__`` / ``__index__`` / ``__key__`` fields and writes output shard
``shard-XXXXXX.tar`` as soon as every sample of the source shard has arrived, in source order, so
the derived dataset mirrors its source exactly (same shard names, keys and order). Under DDP each
rank writes the shards it read; rank 0 writes the manifest.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
import torch
from lightning.pytorch.callbacks import BasePredictionWriter

from videoworld.data.shards import read_manifest, write_shard


class MirrorShardWriter(BasePredictionWriter):
    """Write predictions to ``<data_dir>/<output>/<split>/`` mirroring the source shards.

    Args:
        output: name of the derived dataset (``tokens`` or ``codes``).
        source: the dataset the predict split reads (``frames``).
        recipe: recorded in the manifest (e.g. ``tokenizer export``).
    """

    def __init__(
        self, output: str = "tokens", source: str = "frames", recipe: str = "export"
    ) -> None:
        super().__init__(write_interval="batch")
        self.output, self.source, self.recipe = output, source, recipe
        self._pending: dict[str, dict[int, dict[str, Any]]] = defaultdict(dict)
        self._counts: dict[str, int] = {}
        self._written: dict[str, int] = {}

    def _dirs(self, trainer: L.Trainer) -> tuple[Path, Path, str]:
        dm = trainer.datamodule
        split = dm.hparams.predict_split
        return dm.split_dir(self.source, split), dm.split_dir(self.output, split), split

    def on_predict_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        src, _, _ = self._dirs(trainer)
        self._counts = dict(read_manifest(src)["shard_counts"])
        self._pending.clear()
        self._written.clear()

    def write_on_batch_end(
        self, trainer, pl_module, prediction, batch_indices, batch, batch_idx, dataloader_idx=0
    ):
        _, out_dir, _ = self._dirs(trainer)
        arrays = {
            k: v.detach().cpu().numpy() if torch.is_tensor(v) else np.asarray(v)
            for k, v in prediction.items()
        }
        for row, (shard, index, key) in enumerate(
            zip(batch["__shard__"], batch["__index__"].tolist(), batch["__key__"])
        ):
            self._pending[shard][index] = {"__key__": key, **{k: a[row] for k, a in arrays.items()}}
            if len(self._pending[shard]) == self._counts[shard]:
                samples = self._pending.pop(shard)
                index_from_name = int(shard.split("-")[1].split(".")[0])
                self._written[shard] = write_shard(
                    out_dir, index_from_name, (samples[i] for i in sorted(samples))
                )

    def on_predict_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        src, out_dir, split = self._dirs(trainer)
        if self._pending:
            missing = {s: self._counts[s] - len(v) for s, v in self._pending.items()}
            raise RuntimeError(
                f"export to {out_dir}: shards incomplete at the end of predict: {missing}"
            )
        gathered = [self._written]
        if trainer.world_size > 1:
            gathered = [None] * trainer.world_size
            torch.distributed.all_gather_object(gathered, self._written)
        if trainer.is_global_zero:
            from videoworld.data.shards import ShardSetWriter

            writer = ShardSetWriter(out_dir, recipe=self.recipe)
            for part in gathered:
                for shard, count in part.items():
                    writer.record(int(shard.split("-")[1].split(".")[0]), count)
            writer.finish(source=str(src), mirrors=self.source)
