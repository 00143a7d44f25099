"""IDM data: frames + LDM codes + action labels of a small labelled subset (supplement A).

The IDM is the only trained stage that reads labels (``label_free = False``): it zips
``frames/<split>`` (``frames.png``, ``meta.json``) with the LDM export ``codes/<split>``
(``codes.npy``) by key. Training keeps only a labelled subset of the train split, chosen *by game
or episode*: the group of a sample is the part of its key before the first ``_`` (``g000123`` of
``g000123_p045``, ``e000007`` of ``e000007_t0120``, see docs/ARCHITECTURE.md). Groups are ranked by
``sha256(f"{label_seed}:{group}")`` and the first ``label_games`` (or ``label_fraction`` of them,
at least one) are labelled, so the subset depends only on the seed and the set of groups, never on
shard order, and a larger fraction contains every smaller one. Validation reads the whole val
split, which holds other games / episodes than train by construction of the data recipes.

A clip of 1+H frames starting at state x_t yields one sample: x_t, x_{t+1}, the H code ids, and
the action a_t that led from x_t to x_{t+1} (Go: the first move of the clip as a class
``row * size + col`` in sgfmill coordinates, ``size**2`` for pass; robot: the first 7-D relative
action of the clip, or with ``chunk`` > 1 its first ``chunk`` actions, the ones whose frames the H
codes summarise).
"""

from __future__ import annotations

import hashlib
import json
import math
import tarfile
from collections import Counter
from collections.abc import Iterable
from functools import partial
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
import torch

from videoworld.data.datamodule import ShardDataModule
from videoworld.data.shards import list_shards

ACTION_DIM = 7  # xyz, Euler angles, gripper (CALVIN relative actions)


# ------------------------------------------------------------------------- labelled subset
def group_of(key: str) -> str:
    """Game / episode id of a sample key: ``g000123_p045`` -> ``g000123``."""
    return key.split("_", 1)[0]


def _rank(seed: int, group: str) -> str:
    return hashlib.sha256(f"{seed}:{group}".encode()).hexdigest()


def labelled_groups(
    groups: Iterable[str], fraction: float = 1.0, count: int | None = None, seed: int = 0
) -> set[str]:
    """The labelled games / episodes: the ``count`` (or ``ceil(fraction * n)``, at least 1)
    groups of lowest hash rank under ``seed``."""
    ranked = sorted(set(groups), key=partial(_rank, seed))
    if count is None:
        if not 0.0 < fraction <= 1.0:
            raise ValueError(f"label_fraction={fraction} must be in (0, 1]")
        count = max(1, math.ceil(fraction * len(ranked) - 1e-9))
    if count < 1:
        raise ValueError(f"label_games={count} must be at least 1")
    return set(ranked[:count])


def shard_keys(shard: Path) -> list[str]:
    """Sample keys of one shard in order, from the tar headers only (no member is decoded)."""
    keys: list[str] = []
    with tarfile.open(shard) as tar:
        for member in tar:
            base = member.name.rsplit("/", 1)
            stem = base[-1].split(".", 1)[0]
            key = (base[0] + "/" + stem) if len(base) == 2 else stem
            if not keys or keys[-1] != key:
                keys.append(key)
    return keys


def _keep_labelled(sample: dict, groups: frozenset[str]) -> bool:
    return group_of(sample["__key__"]) in groups


# ------------------------------------------------------------------------- labels from meta.json
def _point_class(move: Any, size: int) -> int:
    """One move in any of the forms a meta.json may use -> class id (pass = size**2)."""
    if move is None:
        return size * size
    if isinstance(move, bool):
        raise TypeError(f"move {move!r} is not a move")
    if isinstance(move, (int, np.integer)):
        if not 0 <= int(move) <= size * size:
            raise ValueError(f"move class {move} out of range 0..{size * size}")
        return int(move)
    if isinstance(move, str):
        if move.lower() in ("pass", "", "tt"):
            return size * size
        from sgfmill import common

        point = common.move_from_vertex(move, size)
        return size * size if point is None else point[0] * size + point[1]
    if isinstance(move, dict):
        return _point_class(move.get("move", move.get("point")), size)
    seq = list(move)
    if len(seq) == 2 and isinstance(seq[0], str) and seq[0].lower() in ("b", "w"):
        return _point_class(seq[1], size)  # (colour, move)
    if len(seq) == 2 and all(isinstance(v, (int, np.integer)) for v in seq):
        return int(seq[0]) * size + int(seq[1])  # (row, col)
    raise ValueError(f"cannot read a Go move from {move!r}")


def move_label(meta: dict, size: int = 9) -> int:
    """Class of the move from x_t to x_{t+1}: ``meta["move"]``, else the first of ``meta["moves"]``."""
    if "move" in meta:
        return _point_class(meta["move"], size)
    if meta.get("moves"):
        return _point_class(meta["moves"][0], size)
    raise KeyError(f"meta.json has neither 'move' nor 'moves' (keys: {sorted(meta)})")


def action_label(meta: dict, chunk: int = 1) -> np.ndarray:
    """The 7-D relative action from x_t to x_{t+1}: the first of ``meta["actions"]`` or
    ``meta["rel_actions"]``, else ``meta["action"]``. With ``chunk`` > 1 the clip's first
    ``chunk`` actions, [chunk, 7]."""
    for name in ("actions", "rel_actions"):
        if name in meta:
            acts = np.asarray(meta[name], dtype=np.float32).reshape(-1, ACTION_DIM)
            if chunk == 1:
                return acts[0]
            if len(acts) < chunk:
                raise ValueError(
                    f"chunk {chunk} needs {chunk} actions per clip; this clip holds "
                    f"{len(acts)} (its H): use chunk <= H"
                )
            return acts[:chunk]
    if "action" in meta:
        if chunk != 1:
            raise ValueError(f"chunk {chunk} needs a clip's 'actions'; this meta.json has one")
        return np.asarray(meta["action"], dtype=np.float32).reshape(ACTION_DIM)
    raise KeyError(f"meta.json has no 'actions', 'rel_actions' or 'action' (keys: {sorted(meta)})")


def code_ids(codes: np.ndarray) -> np.ndarray:
    """``codes.npy`` -> int64 ids. The contract stores int16, but a 64,000-code FSQ codebook
    ([8,8,8,5,5,5]) overflows it: ids >= 32768 arrive negative, so int16 is read as its uint16
    bit pattern (lossless for any codebook up to 65,536 codes)."""
    codes = np.asarray(codes)
    if codes.dtype == np.int16:
        codes = codes.view(np.uint16)
    return codes.astype(np.int64)


# ------------------------------------------------------------------------- the data module
class IDMData(ShardDataModule):
    """Frames, LDM codes and action labels; the train split cut to a labelled subset by group.

    Args (besides :class:`ShardDataModule`'s):
        domain: ``go`` (labels are moves) or ``robot`` (7-D actions).
        label_fraction: share of train games / episodes that are labelled (0, 1].
        label_games: a number of labelled games / episodes instead (overrides the fraction).
        label_seed: seed of the labelled subset (default: ``seed``).
        board_size: Go board size (classes = size**2 + 1).
        chunk: robot: actions per sample, ``[chunk, 7]`` when > 1 (the IDM's ``chunk``).
    """

    sources: ClassVar[dict[str, tuple[str, ...]]] = {
        "frames": ("frames.png", "meta.json"),
        "codes": ("codes.npy",),
    }
    label_free: ClassVar[bool] = False
    make_target: ClassVar[str] = "make ldm (its export writes codes/<split>)"

    def __init__(
        self,
        domain: Literal["go", "robot"] = "go",
        label_fraction: float = 1.0,
        label_games: int | None = None,
        label_seed: int | None = None,
        board_size: int = 9,
        chunk: int = 1,
        **kwargs: Any,
    ) -> None:
        super().__init__(**kwargs)
        if chunk < 1 or (chunk > 1 and domain != "robot"):
            raise ValueError(f"chunk={chunk}: use 1, or chunk > 1 with domain 'robot' only")
        self.domain = domain
        self._subset: dict[str, Any] | None = None

    # -- labelled subset -----------------------------------------------------------------------
    def labelled_subset(self) -> dict[str, Any]:
        """Scan the train split's keys once and choose the labelled groups.

        Returns ``groups`` (set), ``counts`` (labelled samples per shard, in shard order) and a
        ``summary`` (numbers the run records: groups and samples, labelled and total)."""
        if self._subset is None:
            hp = self.hparams
            split_dir = self.split_dir(next(iter(self.sources)), hp.train_split)
            self.shard_names(hp.train_split)  # checks that every source exists and mirrors
            keys = [shard_keys(p) for p in list_shards(split_dir)]
            all_groups = Counter(group_of(k) for ks in keys for k in ks)
            seed = hp.seed if hp.label_seed is None else hp.label_seed
            chosen = labelled_groups(all_groups, hp.label_fraction, hp.label_games, seed)
            counts = [sum(group_of(k) in chosen for k in ks) for ks in keys]
            self._subset = {
                "groups": chosen,
                "counts": counts,
                "summary": {
                    "label_fraction": hp.label_fraction,
                    "label_games": hp.label_games,
                    "label_seed": seed,
                    "labelled_groups": len(chosen),
                    "total_groups": len(all_groups),
                    "labelled_samples": sum(counts),
                    "total_samples": sum(all_groups.values()),
                },
            }
        return self._subset

    def sample_filter(self, split: str, train: bool):
        if not train:
            return None  # validation / test: the whole split
        return partial(_keep_labelled, groups=frozenset(self.labelled_subset()["groups"]))

    def shard_counts(self, split: str, train: bool) -> list[int]:
        if not train:
            return super().shard_counts(split, train)
        return self.labelled_subset()["counts"]

    # -- decoding ------------------------------------------------------------------------------
    def decode(self, sample: dict[str, Any]) -> dict[str, Any]:
        """frames (uint8 [2, 3, S, S]: x_t, x_{t+1}), codes (int64 [H]) and the label."""
        out = super().decode(sample)
        out["frames"] = out["frames"][:2].contiguous()
        out["codes"] = torch.from_numpy(code_ids(sample["codes.npy"]))
        meta = sample["meta.json"]
        if isinstance(meta, (bytes, str)):
            meta = json.loads(meta)
        if self.domain == "go":
            out["move"] = torch.tensor(move_label(meta, self.hparams.board_size))
        else:
            out["action"] = torch.from_numpy(action_label(meta, self.hparams.chunk))
            if "robot_obs" in meta:  # the robot state at x_t (read by an IDM with proprio)
                out["robot_obs"] = torch.tensor(meta["robot_obs"][0], dtype=torch.float32)
        return out
