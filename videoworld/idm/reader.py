"""The non-learned Go "IDM" of the public release: read both boards, the move is their difference.

``reader_moves(x_t, x_{t+1})`` reads the stones of both frames with the renderer's exact reader
(:meth:`videoworld.go.render.BoardRenderer.read_many`) and returns the class of the point that
went from empty to a stone (``row * size + col``, sgfmill coordinates), ``size**2`` (pass) when
the board did not change, and :data:`UNREADABLE` when no single new stone explains the change
(a misread or impossible board: counted as wrong). Captures only turn stones into empty points,
so they do not confuse it.
"""

from __future__ import annotations

import numpy as np
import torch

UNREADABLE = -1


def move_from_grids(before: np.ndarray, after: np.ndarray) -> int:
    """Class of the move between two 0/1/2 grids (:func:`videoworld.go.render.move_between`)."""
    from videoworld.go.render import move_between

    before, after = np.asarray(before), np.asarray(after)
    if before.shape != after.shape:
        raise ValueError(f"boards differ in shape: {before.shape} vs {after.shape}")
    size = before.shape[0]
    move = move_between(before, after)
    if move is None:
        return size * size
    if move == "unknown":
        return UNREADABLE
    return move[0] * size + move[1]


def _hwc_uint8(frames: torch.Tensor) -> np.ndarray:
    """[B, 3, S, S] uint8, or float in [0, 1] -> [B, S, S, 3] uint8."""
    if frames.dtype != torch.uint8:
        frames = (frames.float().clamp(0, 1) * 255).round().to(torch.uint8)
    return np.ascontiguousarray(frames.detach().cpu().permute(0, 2, 3, 1).numpy())


def reader_moves(
    frames_t: torch.Tensor, frames_next: torch.Tensor, board_size: int = 9
) -> torch.Tensor:
    """Move classes read off two batches of rendered frames [B, 3, S, S] -> long [B].

    Raises ``ValueError`` (from the renderer) when S is too small to hold the board."""
    from videoworld.go.render import get_renderer

    reader = get_renderer(frames_t.shape[-1], board_size)
    before, after = (
        reader.read_many(_hwc_uint8(frames_t)),
        reader.read_many(_hwc_uint8(frames_next)),
    )
    return torch.tensor([move_from_grids(b, a) for b, a in zip(before, after)], dtype=torch.long)
