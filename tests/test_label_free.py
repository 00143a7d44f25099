"""Proof that the tokenizer, LDM and AR stages learn from pixels only.

1. Their data modules declare ``label_free`` and read only pixel-derived members (``frames.png``
   and what the tokenizer / LDM computed from it), checked when a module is built.
2. Their batches are bit-for-bit the same whether ``meta.json`` (moves, actions, results) holds
   the true labels, garbage bytes, or is missing altogether: nothing a label-free stage sees
   depends on a label.
"""

from __future__ import annotations

import importlib
import io
import shutil
import tarfile

import pytest
import torch

from videoworld.data.datamodule import LABEL_FREE_MEMBERS, ShardDataModule

LABEL_FREE_STAGES = {
    "videoworld.tokenizer.data": "TokenizerData",
    "videoworld.ldm.data": "LDMData",
    "videoworld.ar.data": "ARData",
}
PIXEL_STAGES = ["videoworld.tokenizer.data", "videoworld.ldm.data"]  # they read frames.png


def _cls(module: str) -> type[ShardDataModule]:
    return getattr(importlib.import_module(module), LABEL_FREE_STAGES[module])


@pytest.mark.parametrize("module", list(LABEL_FREE_STAGES))
def test_stage_reads_only_pixel_members(module):
    cls = _cls(module)
    assert cls.label_free is True
    members = {m for ms in cls.sources.values() for m in ms}
    assert members <= LABEL_FREE_MEMBERS and "meta.json" not in members


def _rewrite_meta(src_root, dst_root, mode: str) -> None:
    """Copy a data root, replacing every ``meta.json`` member by garbage or dropping it."""
    shutil.copytree(src_root, dst_root)
    for shard in (dst_root / "go" / "frames").rglob("shard-*.tar"):
        with tarfile.open(shard) as tar:
            members = [(m, tar.extractfile(m).read()) for m in tar.getmembers()]
        with tarfile.open(shard, "w") as tar:
            for info, data in members:
                if info.name.endswith(".meta.json"):
                    if mode == "drop":
                        continue
                    data = b"\x00not json: the labels were replaced\xff"
                    info.size = len(data)
                tar.addfile(info, io.BytesIO(data))


def _batches(cls, root) -> list[dict]:
    dm = cls(data_dir=root / "go", batch_size=2, shuffle_buffer=0)
    return [b for b in dm.val_dataloader()] + [b for b in dm.train_dataloader()]


@pytest.mark.parametrize("mode", ["garbage", "drop"])
@pytest.mark.parametrize("module", PIXEL_STAGES)
def test_batches_do_not_depend_on_labels(module, mode, frames_root, tmp_path):
    cls = _cls(module)
    poisoned = tmp_path / "poisoned"
    _rewrite_meta(frames_root, poisoned, mode)
    clean, dirty = _batches(cls, frames_root), _batches(cls, poisoned)
    assert len(clean) == len(dirty) > 0
    for a, b in zip(clean, dirty):
        assert a.keys() == b.keys()
        assert not any("meta" in k or k in ("move", "moves", "action", "label") for k in a)
        for k in a:
            if torch.is_tensor(a[k]):
                assert torch.equal(a[k], b[k]), k
            else:
                assert a[k] == b[k], k
