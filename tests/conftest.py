"""Shared fixtures: a tiny data root made at test time, and redirected run folders.

``frames_root`` is a ``VW_DATA``-style root holding ``go/frames/{train,val,test}/`` shards that
follow the frames contract of docs/ARCHITECTURE.md. It is written with the project's own shard
writer at test time (never checked in).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from videoworld.data import ShardSetWriter

TINY_SIZE = 32
TINY_H = 2


@pytest.fixture
def one_thread():
    """One intra-op torch thread for tests of tiny models: on a shared 2-core machine two threads
    only contend (~10x slower). A test file opts in with
    ``pytestmark = pytest.mark.usefixtures("one_thread")``."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def _toy_clip(rng: np.random.Generator, size: int, frames: int) -> np.ndarray:
    """A board-like clip: a grid and one more disc per frame (stand-in until Go shards are used)."""
    import cv2

    board = np.full((size, size, 3), (200, 160, 90), np.uint8)
    step = size // 8
    for i in range(1, 8):
        cv2.line(board, (i * step, 0), (i * step, size - 1), (40, 30, 20), 1)
        cv2.line(board, (0, i * step), (size - 1, i * step), (40, 30, 20), 1)
    out = []
    for k in range(frames):
        if k:
            x, y = rng.integers(1, 8, size=2) * step
            colour = (20, 20, 20) if k % 2 else (235, 235, 235)
            cv2.circle(board, (int(x), int(y)), step // 2, colour, -1)
        out.append(board.copy())
    return np.concatenate(out, axis=1)


def write_toy_frames(
    root: Path,
    games: dict[str, int],
    H: int = TINY_H,
    size: int = TINY_SIZE,
    clips_per_shard: int = 4,
    shards: int = 2,
    seed: int = 0,
) -> Path:
    rng = np.random.default_rng(seed)
    for split, n_shards in games.items():
        writer = ShardSetWriter(root / "go" / "frames" / split, recipe="tests.toy")
        for s in range(n_shards):
            samples = [
                {
                    "__key__": f"g{s:06d}_p{p:03d}",
                    "frames.png": _toy_clip(rng, size, 1 + H),
                    "meta.json": {"game_id": s, "ply": p, "move": int(rng.integers(0, 82))},
                }
                for p in range(clips_per_shard)
            ]
            writer.write(s, samples)
        writer.finish(source="toy", H=H, image_size=size)
    return root


@pytest.fixture(scope="session")
def frames_root(tmp_path_factory) -> Path:
    """VW_DATA root with tiny go/frames/{train,val,test} shards (4 clips per shard)."""
    root = tmp_path_factory.mktemp("vw_data")
    return write_toy_frames(root, {"train": 4, "val": 2, "test": 2})


@pytest.fixture
def vw_env(tmp_path, frames_root, monkeypatch) -> dict[str, str]:
    """Point VW_DATA at the tiny data root and VW_RUNS at a fresh folder."""
    runs = tmp_path / "runs"
    monkeypatch.setenv("VW_DATA", str(frames_root))
    monkeypatch.setenv("VW_RUNS", str(runs))
    return {"VW_DATA": str(frames_root), "VW_RUNS": str(runs)}


def repo_root() -> Path:
    return Path(__file__).resolve().parents[1]


os.environ.setdefault("PYTHONWARNINGS", "ignore")
