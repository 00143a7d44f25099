"""Reading shards: one LightningDataModule base for every stage.

The pipeline is WebDataset's: shard list -> split by node (rank) -> split by worker -> per-worker
shard shuffle -> tar members (only the members a stage asks for are read) -> sample shuffle
buffer -> decode -> batch in the worker -> :class:`webdataset.WebLoader`.

Shards are assigned to ranks and workers *before* any shuffling, so the assignment is fixed and
each sample is seen exactly once per epoch across all ranks and workers. When the shard count does
not split evenly, the training loader is cut to the smallest rank's batch count (``with_epoch``),
so DDP ranks never wait on each other; ``resampled: true`` (for many nodes) draws shards with
replacement instead and needs ``epoch_samples``.

Stages that must not see labels (tokenizer, LDM, AR) declare ``label_free = True``; their sources
may then only name members in :data:`LABEL_FREE_MEMBERS`, checked when the module is built.
"""

from __future__ import annotations

import math
import random
import warnings
from collections.abc import Callable, Iterator
from functools import partial
from pathlib import Path
from typing import Any, ClassVar

import lightning as L
import numpy as np
import torch
import webdataset as wds
from webdataset.tariterators import tarfile_samples

from videoworld.data.shards import decode_member, list_shards, read_manifest

#: members computed from pixels alone; the only ones label-free stages may read.
LABEL_FREE_MEMBERS = frozenset({"frames.png", "tokens.npy", "codes.npy"})


def _zip_sources(
    shard_names: Iterator[dict], roots: dict[str, Path], members: dict[str, tuple[str, ...]]
) -> Iterator[dict]:
    """For each shard name, read the same shard of every source and merge samples by key."""
    keep = wanted_all(members)
    for item in shard_names:
        name = item["url"]
        streams = []
        for source, root in roots.items():
            wanted = members[source]
            select = partial(_wanted, wanted=wanted)
            streams.append(tarfile_samples([{"url": str(root / name)}], select_files=select))
        for index, parts in enumerate(zip(*streams, strict=True)):
            key = parts[0]["__key__"]
            sample: dict[str, Any] = {"__key__": key, "__shard__": name, "__index__": index}
            for source, part in zip(roots, parts):
                if part["__key__"] != key:
                    raise ValueError(
                        f"shard {name}: source {source!r} has key {part['__key__']!r} where "
                        f"{key!r} was expected; derived shards must mirror their source "
                        f"(re-run the export step that wrote {roots[source]})"
                    )
                sample.update({k: v for k, v in part.items() if k in keep})
            yield sample


def _wanted(fname: str, wanted: tuple[str, ...]) -> bool:
    return fname.split(".", 1)[-1] in wanted if "." in fname else False


def wanted_all(members: dict[str, tuple[str, ...]]) -> set[str]:
    return {m for ms in members.values() for m in ms}


def _decode_members(sample: dict, members: set[str]) -> dict:
    out = {k: sample[k] for k in ("__key__", "__shard__", "__index__")}
    for name in members:
        if name not in sample:
            raise KeyError(f"sample {sample['__key__']!r} has no member {name!r}")
        out[name] = decode_member(name, sample[name])
    return out


def _rank_batches(counts: list[int], world: int, workers: int, batch_size: int) -> list[int]:
    """Full batches each rank yields, with shards split by rank then by worker."""
    out = []
    for rank in range(world):
        mine = counts[rank::world]
        out.append(sum(sum(mine[w::workers]) // batch_size for w in range(workers)))
    return out


class ShardDataModule(L.LightningDataModule):
    """Base data module: streams ``<data_dir>/<source>/<split>/`` shards of one or more sources.

    Subclasses set ``sources`` (source name -> members to read), ``label_free`` and implement
    :meth:`decode` (raw decoded members -> dict of uint8 / integer tensors; float conversion is the
    LightningModule's job).

    ``predict_batch_size`` sets the samples per batch of the predict (export) loader, ``None``:
    ``batch_size``. An export does no backward pass, so it can take larger batches than a fit.
    """

    sources: ClassVar[dict[str, tuple[str, ...]]] = {"frames": ("frames.png",)}
    label_free: ClassVar[bool] = True
    make_target: ClassVar[str] = "make data"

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
        predict_batch_size: int | None = None,
        seed: int = 0,
    ) -> None:
        super().__init__()
        self.save_hyperparameters()
        # a subclass may expose only some of these arguments: keep the base's values too
        base = dict(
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
            predict_batch_size=predict_batch_size,
            seed=seed,
        )
        for key, value in base.items():
            self.hparams.setdefault(key, value)
        self.data_dir = Path(data_dir)
        if self.label_free:
            bad = wanted_all(self.sources) - LABEL_FREE_MEMBERS
            if bad:
                raise ValueError(
                    f"{type(self).__name__} is label-free but reads {sorted(bad)}; label-free "
                    f"stages may read only {sorted(LABEL_FREE_MEMBERS)}"
                )

    # -- subclass hook -------------------------------------------------------------------------
    def decode(self, sample: dict[str, Any]) -> dict[str, Any]:
        """Turn decoded members into tensors (default: frames.png -> uint8 [T, 3, S, S])."""
        frames = torch.from_numpy(np.ascontiguousarray(sample["frames.png"]))
        size = frames.shape[0]
        return {"frames": frames.unflatten(1, (-1, size)).permute(1, 3, 0, 2).contiguous()}

    def sample_filter(self, split: str, train: bool) -> Callable[[dict], bool] | None:
        """Optional predicate on raw samples (``__key__`` and undecoded members), applied before
        shuffling and decoding (the IDM keeps its labelled subset this way). Default: keep all."""
        return None

    def shard_counts(self, split: str, train: bool) -> list[int]:
        """Samples per shard that :meth:`sample_filter` keeps, in shard order (sizes the epoch)."""
        return list(self.manifest(split)["shard_counts"].values())

    # -- plumbing ------------------------------------------------------------------------------
    def split_dir(self, source: str, split: str) -> Path:
        return self.data_dir / source / split

    def manifest(self, split: str, source: str | None = None) -> dict:
        source = source or next(iter(self.sources))
        return read_manifest(self.split_dir(source, split), self.make_target)

    def shard_names(self, split: str) -> list[str]:
        first = next(iter(self.sources))
        manifest = self.manifest(split, first)
        names = [p.name for p in list_shards(self.split_dir(first, split))]
        if not names:
            raise FileNotFoundError(
                f"no shards in {self.split_dir(first, split)}: run '{self.make_target}' first"
            )
        for source in self.sources:
            other = self.manifest(split, source)
            if other.get("shard_counts") != manifest.get("shard_counts"):
                raise ValueError(
                    f"{self.split_dir(source, split)} does not mirror "
                    f"{self.split_dir(first, split)} (different shards or counts): re-run the "
                    f"step that exports {source!r}"
                )
        return names

    def dataset(self, split: str, train: bool) -> wds.DataPipeline:
        names = self.shard_names(split)
        roots = {s: self.split_dir(s, split) for s in self.sources}
        rng_seed = self.hparams.seed
        if train and self.hparams.resampled:
            stages: list = [wds.ResampledShards([{"url": n} for n in names], seed=rng_seed)]
        else:
            stages = [wds.SimpleShardList(names), wds.split_by_node, wds.split_by_worker]
            if train:
                stages.append(wds.detshuffle(bufsize=len(names), seed=rng_seed))
        stages.append(partial(_zip_sources, roots=roots, members=self.sources))
        keep = self.sample_filter(split, train)
        if keep is not None:
            stages.append(wds.select(keep))
        if train and self.hparams.shuffle_buffer > 1:
            stages.append(wds.shuffle(self.hparams.shuffle_buffer, rng=random.Random(rng_seed)))
        members = wanted_all(self.sources)
        stages.append(wds.map(partial(_decode_members, members=members)))
        stages.append(wds.map(self._decode_keep_key))
        return wds.DataPipeline(*stages)

    def _decode_keep_key(self, sample: dict) -> dict:
        out = self.decode(sample)
        for k in ("__key__", "__shard__", "__index__"):
            out[k] = sample[k]
        return out

    def loader(self, split: str, train: bool, batch_size: int | None = None) -> wds.WebLoader:
        bs, workers = batch_size or self.hparams.batch_size, self.hparams.num_workers
        loader = wds.WebLoader(
            self.dataset(split, train),
            batch_size=bs,
            num_workers=workers,
            drop_last=train,
            persistent_workers=workers > 0,
        )
        if not train:
            return loader
        world = self.trainer.world_size if self.trainer is not None else 1
        if self.hparams.resampled:
            if not self.hparams.epoch_samples:
                raise ValueError("resampled: true needs epoch_samples (samples per rank per epoch)")
            return loader.with_epoch(nbatches=math.ceil(self.hparams.epoch_samples / bs))
        counts = self.shard_counts(split, train)
        per_rank = _rank_batches(counts, world, max(workers, 1), bs)
        n = min(per_rank)
        if self.hparams.epoch_samples:
            n = min(n, math.ceil(self.hparams.epoch_samples / bs))
        if n == 0:
            raise ValueError(
                f"split {split!r} has {sum(counts)} samples in {len(counts)} shards: too few for "
                f"batch_size {bs} x {world} rank(s) x {max(workers, 1)} worker(s); lower batch_size "
                f"or num_workers, or write more shards"
            )
        if len(set(per_rank)) > 1:
            warnings.warn(
                f"shards of {split!r} do not split evenly over {world} ranks x "
                f"{max(workers, 1)} workers: batches per rank {per_rank}; each epoch is cut to "
                f"{n} batches per rank",
                stacklevel=2,
            )
        return loader.with_epoch(nbatches=n)

    def train_dataloader(self):
        return self.loader(self.hparams.train_split, train=True)

    def val_dataloader(self):
        return self.loader(self.hparams.val_split, train=False)

    def test_dataloader(self):
        return self.loader(self.hparams.test_split, train=False)

    def predict_dataloader(self):
        size = self.hparams.get("predict_batch_size")
        return self.loader(self.hparams.predict_split, train=False, batch_size=size)
