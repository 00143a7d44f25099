"""Writing WebDataset shards: one helper used by every recipe and every export step.

A dataset is a folder ``<root>/<split>/`` of shards ``shard-000000.tar`` ... and a
``manifest.json``. Shards are written through :class:`webdataset.ShardWriter` under a temporary
name (``.tar.partial``) and renamed when closed, so a killed recipe never leaves half a shard, and
re-running a recipe skips the shards that are complete. A recipe therefore splits its work into
deterministic units, one unit per shard index (e.g. games 0..49 -> shard 0).

Derived datasets (token ids from the tokenizer, code ids from the LDM) mirror their source
one-to-one: the same shard names, the same samples in the same order, the same keys. Readers zip
them by key (see :mod:`videoworld.data.datamodule`).
"""

from __future__ import annotations

import io
import json
import os
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import webdataset as wds

SHARD_PATTERN = "shard-%06d.tar"
PARTIAL_SUFFIX = ".partial"
MANIFEST = "manifest.json"


def encode_member(name: str, value: Any) -> bytes:
    """Encode one sample member by its extension: ``.png`` (uint8 HxWx3 RGB or HxW), ``.npy``
    (any array, dtype kept), ``.json`` (any JSON value), ``.txt`` (str). Bytes pass through."""
    if isinstance(value, bytes):
        return value
    ext = name.rsplit(".", 1)[-1]
    if ext == "png":
        arr = np.ascontiguousarray(value)
        if arr.dtype != np.uint8:
            raise TypeError(f"member {name!r}: PNG needs uint8, got {arr.dtype}")
        if arr.ndim == 3:
            arr = cv2.cvtColor(arr, cv2.COLOR_RGB2BGR)
        ok, buf = cv2.imencode(".png", arr)
        if not ok:
            raise ValueError(f"member {name!r}: PNG encoding failed for shape {arr.shape}")
        return buf.tobytes()
    if ext == "npy":
        out = io.BytesIO()
        np.save(out, np.asarray(value), allow_pickle=False)
        return out.getvalue()
    if ext == "json":
        return json.dumps(value).encode()
    if ext == "txt":
        return str(value).encode()
    raise ValueError(f"member {name!r}: unknown extension {ext!r} (use png, npy, json or txt)")


def decode_member(name: str, data: bytes) -> Any:
    """Inverse of :func:`encode_member`: PNG -> uint8 RGB array, NPY -> array, JSON -> value."""
    ext = name.rsplit(".", 1)[-1]
    if ext == "png":
        arr = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
        if arr is None:
            raise ValueError(f"member {name!r}: not a PNG image")
        return cv2.cvtColor(arr, cv2.COLOR_BGR2RGB) if arr.ndim == 3 else arr
    if ext == "npy":
        return np.load(io.BytesIO(data), allow_pickle=False)
    if ext == "json":
        return json.loads(data)
    if ext == "txt":
        return data.decode()
    return data


def shard_path(split_dir: Path, index: int) -> Path:
    return Path(split_dir) / (SHARD_PATTERN % index)


def list_shards(split_dir: Path) -> list[Path]:
    """Complete shards of a split, sorted by name (partial ones are not listed)."""
    return sorted(Path(split_dir).glob("shard-*.tar"))


def first_members(
    split_dir: Path, member: str, n: int | None = None, make_target: str = "make data"
) -> list:
    """The decoded ``member`` of the first ``n`` samples of a split (all when ``n`` is None), in
    shard order (fewer when the split is smaller; an empty split says which target makes it)."""
    out: list = []
    for shard in list_shards(split_dir):
        for sample in wds.WebDataset(str(shard), shardshuffle=False):
            out.append(decode_member(member, sample[member]))
            if len(out) == n:
                return out
    if not out:
        raise FileNotFoundError(f"no samples in {split_dir}: run '{make_target}' first")
    return out


def read_manifest(split_dir: Path, make_target: str = "make data") -> dict:
    """Read ``manifest.json`` of a split, with an error that says which target makes it."""
    path = Path(split_dir) / MANIFEST
    if not path.is_file():
        raise FileNotFoundError(
            f"no dataset at {split_dir} (missing {MANIFEST}): run '{make_target}' first"
        )
    return json.loads(path.read_text())


def write_shard(split_dir: Path | str, index: int, samples: Iterable[Mapping[str, Any]]) -> int:
    """Write shard ``index`` of ``split_dir`` atomically through :class:`webdataset.ShardWriter`.

    The shard is written as ``shard-XXXXXX.tar.partial`` and renamed when closed; on any error the
    partial file is removed and the error re-raised. Safe to call from worker processes.
    """
    split_dir = Path(split_dir)
    split_dir.mkdir(parents=True, exist_ok=True)
    pattern = str(split_dir / (SHARD_PATTERN + PARTIAL_SUFFIX))

    def _rename(fname: str) -> None:
        os.replace(fname, fname[: -len(PARTIAL_SUFFIX)])

    sink = wds.ShardWriter(pattern, maxcount=1 << 30, start_shard=index, post=_rename, verbose=0)
    count = 0
    try:
        for sample in samples:
            if "__key__" not in sample:
                raise KeyError(f"sample for shard {SHARD_PATTERN % index} has no '__key__'")
            sink.write(
                {k: (v if k == "__key__" else encode_member(k, v)) for k, v in sample.items()}
            )
            count += 1
    except BaseException:
        sink.tarstream.close()
        sink.tarstream = None
        Path(pattern % index).unlink(missing_ok=True)
        raise
    sink.close()
    return count


class ShardSetWriter:
    """Writes the shards of one split of one dataset, unit by unit, atomically and resumably.

    ``write(index, samples)`` writes shard ``index`` from an iterable of samples (dicts with a
    ``__key__`` and members named with their extension, values as accepted by
    :func:`encode_member`). A shard that already exists complete is skipped and its count is read
    back from the previous manifest, so re-running a recipe only writes what is missing.
    ``finish(**fields)`` writes ``manifest.json`` with the counts and the given fields.
    """

    def __init__(self, split_dir: Path | str, recipe: str, recipe_version: str = "1") -> None:
        self.dir = Path(split_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.recipe = recipe
        self.recipe_version = recipe_version
        for stale in self.dir.glob(f"*{PARTIAL_SUFFIX}"):
            stale.unlink()  # left by a killed run
        old = self.dir / MANIFEST
        self._counts: dict[str, int] = {}
        if old.is_file():
            self._counts = dict(json.loads(old.read_text()).get("shard_counts", {}))
        self.written = 0
        self.skipped = 0

    def done(self, index: int) -> bool:
        path = shard_path(self.dir, index)
        return path.is_file() and path.name in self._counts

    def write(self, index: int, samples: Iterable[Mapping[str, Any]]) -> int:
        """Write shard ``index`` unless it is complete; returns its sample count."""
        if self.done(index):
            self.skipped += 1
            return self._counts[SHARD_PATTERN % index]
        return self.record(index, write_shard(self.dir, index, samples))

    def record(self, index: int, count: int) -> int:
        """Note that shard ``index`` was written with ``count`` samples (by :func:`write_shard`,
        e.g. in a worker process; only the process that owns this writer touches the manifest)."""
        self._counts[SHARD_PATTERN % index] = count
        self.written += 1
        self._save({"complete": False})
        return count

    def _save(self, fields: Mapping[str, Any]) -> dict:
        manifest = (
            json.loads((self.dir / MANIFEST).read_text()) if (self.dir / MANIFEST).is_file() else {}
        )
        manifest.update(fields)
        counts = dict(sorted(self._counts.items()))
        manifest.update(
            recipe=self.recipe,
            recipe_version=self.recipe_version,
            split=self.dir.name,
            num_shards=len(counts),
            num_samples=sum(counts.values()),
            shard_counts=counts,
        )
        tmp = self.dir / (MANIFEST + PARTIAL_SUFFIX)
        tmp.write_text(json.dumps(manifest, indent=1))
        os.replace(tmp, self.dir / MANIFEST)
        return manifest

    def finish(self, **fields: Any) -> dict:
        """Write the final manifest (counts, shapes, dtypes, source, ... as given)."""
        return self._save(
            {**fields, "complete": True, "written_at": time.strftime("%Y-%m-%d %H:%M:%S")}
        )
