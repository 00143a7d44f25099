"""The tokenizer's quality bar (issue 4) and the metrics behind it.

- Go: a board reader applied to ``decode(encode(frame))`` must give the same board as on the
  original frame for >= 99.5% of frames and >= 99.95% of intersections. The reader is named as
  ``"module:function"`` (default ``videoworld.go.render:read_board``, the Go stage's reader) and
  imported lazily, so this file needs no Go code; the board read off the original frame is taken
  as the truth, which works on any rendered Go frame without labels.
- Robot frames: PSNR >= 28 dB.
- Codebook usage (share of ids used at least once on the split) >= 50%.
"""

from __future__ import annotations

import importlib
import math
import warnings
from collections.abc import Callable

import numpy as np
import torch
from torch import Tensor

QUALITY_BAR = {
    "go_board_accuracy": 0.995,
    "go_intersection_accuracy": 0.9995,
    "psnr_robot": 28.0,
    "codebook_usage": 0.5,
}

Reader = Callable[[np.ndarray], np.ndarray]


def codebook_stats(counts: Tensor) -> tuple[float, float]:
    """Token counts per id -> (usage = share of ids seen, perplexity = exp(entropy))."""
    counts = counts.double()
    total = counts.sum()
    if total == 0:
        return 0.0, 0.0
    p = counts[counts > 0] / total
    return float((counts > 0).double().mean()), float(torch.exp(-(p * p.log()).sum()))


def load_reader(spec: str | None) -> Reader | None:
    """``"module:function"`` -> the function, or None (with a warning) when it cannot be imported."""
    if not spec:
        return None
    module_name, _, func_name = spec.partition(":")
    try:
        return getattr(importlib.import_module(module_name), func_name)
    except (ImportError, AttributeError) as err:
        warnings.warn(
            f"board reader {spec!r} is not available ({err}); the Go board metric is skipped "
            f"(set model.init_args.board_reader: null to silence this)",
            stacklevel=2,
        )
        return None


def to_rgb_uint8(frames: Tensor) -> np.ndarray:
    """Float frames [N, 3, S, S] in [0, 1] -> uint8 RGB [N, S, S, 3] (what a renderer writes)."""
    arr = (frames.detach().float().clamp(0, 1) * 255).round().to(torch.uint8)
    return arr.permute(0, 2, 3, 1).cpu().numpy()


def _grid(board) -> np.ndarray:
    """A reader's answer as an array: a :class:`videoworld.go.board.Board` (``.grid``) or array."""
    return np.asarray(getattr(board, "grid", board))


class BoardAgreement:
    """Accumulates how often ``reader(reconstruction)`` equals ``reader(original)``."""

    def __init__(self, reader: Reader | None = None) -> None:
        self.reader = reader
        self.boards = 0
        self.boards_equal = 0
        self.points = 0
        self.points_equal = 0

    def update(self, original: Tensor, recon: Tensor) -> None:
        if self.reader is None:
            return
        for a, b in zip(to_rgb_uint8(original), to_rgb_uint8(recon)):
            truth, read = _grid(self.reader(a)), _grid(self.reader(b))
            equal = truth == read
            self.boards += 1
            self.boards_equal += int(equal.all())
            self.points += equal.size
            self.points_equal += int(equal.sum())

    def result(self, strategy=None) -> dict | None:
        """Totals (summed over ranks when a Lightning strategy is given), or None without reader."""
        if self.reader is None:
            return None
        totals = torch.tensor([self.boards, self.boards_equal, self.points, self.points_equal],
                              dtype=torch.float64)  # fmt: skip
        if strategy is not None:
            totals = strategy.reduce(totals.to(strategy.root_device), reduce_op="sum").cpu()
        boards, boards_equal, points, points_equal = (int(v) for v in totals.tolist())
        return {
            "boards": boards,
            "board_accuracy": boards_equal / boards if boards else math.nan,
            "intersections": points,
            "intersection_accuracy": points_equal / points if points else math.nan,
        }
