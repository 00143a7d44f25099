"""The reading base: exact epoch coverage across workers and ranks, label-free guard, mirroring."""

from __future__ import annotations

from collections import Counter
from typing import ClassVar

import numpy as np
import pytest
import torch

from videoworld.data import ShardSetWriter, read_manifest
from videoworld.data.datamodule import ShardDataModule, _rank_batches


def _keys(loader) -> list[str]:
    return [k for batch in loader for k in batch["__key__"]]


def _all_keys(root, split="train") -> set[str]:
    manifest = read_manifest(root / "go" / "frames" / split)
    return {f"g{s:06d}_p{p:03d}" for s in range(manifest["num_shards"]) for p in range(4)}


@pytest.mark.parametrize("workers", [0, 2])
def test_each_sample_once_per_epoch(frames_root, workers):
    dm = ShardDataModule(data_dir=frames_root / "go", batch_size=2, num_workers=workers)
    loader = dm.train_dataloader()
    for _epoch in range(2):
        seen = Counter(_keys(loader))
        assert set(seen) == _all_keys(frames_root) and max(seen.values()) == 1


def test_batches_are_uint8_frames_without_labels(frames_root):
    dm = ShardDataModule(data_dir=frames_root / "go", batch_size=2)
    batch = next(iter(dm.val_dataloader()))
    assert batch["frames"].dtype == torch.uint8
    assert batch["frames"].shape == (2, 3, 3, 32, 32)  # [B, 1+H, 3, S, S]
    assert set(batch) == {"frames", "__key__", "__shard__", "__index__"}


def test_predict_batch_size_sets_only_the_export_batches(frames_root):
    dm = ShardDataModule(
        data_dir=frames_root / "go", batch_size=2, predict_batch_size=3, predict_split="train"
    )
    predict, val = list(dm.predict_dataloader()), next(iter(dm.val_dataloader()))
    assert predict[0]["frames"].shape[0] == 3 and val["frames"].shape[0] == 2
    keys = [k for b in predict for k in b["__key__"]]
    assert sorted(keys) == sorted(_all_keys(frames_root))  # every sample once, none dropped


def test_frames_unflatten_in_tile_order(frames_root):
    dm = ShardDataModule(data_dir=frames_root / "go", batch_size=1)
    batch = next(iter(dm.val_dataloader()))
    from webdataset.tariterators import tarfile_samples

    from videoworld.data import decode_member

    raw = next(
        iter(tarfile_samples([{"url": str(frames_root / "go/frames/val/shard-000000.tar")}]))
    )
    tiled = decode_member("frames.png", raw["frames.png"])
    frame1 = batch["frames"][0, 1].permute(1, 2, 0).numpy()
    assert np.array_equal(frame1, tiled[:, 32:64])


def test_ranks_split_shards_exactly(frames_root, monkeypatch):
    everything: Counter = Counter()
    for rank in range(2):
        monkeypatch.setenv("RANK", str(rank))
        monkeypatch.setenv("WORLD_SIZE", "2")
        dm = ShardDataModule(data_dir=frames_root / "go", batch_size=2, shuffle_buffer=0)
        everything.update(_keys(dm.val_dataloader()))
    assert set(everything) == _all_keys(frames_root, "val") and max(everything.values()) == 1


def test_uneven_split_cuts_to_smallest_rank():
    # 3 shards over 2 ranks: rank 0 gets 2 shards, rank 1 one.
    assert _rank_batches([4, 4, 4], world=2, workers=1, batch_size=2) == [4, 2]
    assert _rank_batches([4, 4, 4, 4], world=2, workers=2, batch_size=4) == [2, 2]


def test_label_free_module_cannot_read_meta():
    class Leaky(ShardDataModule):
        sources: ClassVar = {"frames": ("frames.png", "meta.json")}

    with pytest.raises(ValueError, match="label-free"):
        Leaky()


def test_derived_source_must_mirror(frames_root, tmp_path):
    root = tmp_path / "go"
    (root / "frames").mkdir(parents=True)
    (root / "frames" / "val").symlink_to(frames_root / "go" / "frames" / "val")
    writer = ShardSetWriter(root / "tokens" / "val", recipe="test")
    writer.write(0, [{"__key__": "g000000_p000", "tokens.npy": np.zeros((3, 2, 2), np.uint16)}])
    writer.finish()

    class Zipped(ShardDataModule):
        sources: ClassVar = {"frames": ("frames.png",), "tokens": ("tokens.npy",)}

    with pytest.raises(ValueError, match="does not mirror"):
        Zipped(data_dir=root).val_dataloader()


def test_missing_data_names_make_data(tmp_path):
    dm = ShardDataModule(data_dir=tmp_path / "go")
    with pytest.raises(FileNotFoundError, match="make data"):
        dm.train_dataloader()
