"""Clip-level augmentations of Video-GoBench (paper Sec. 3 / supplement C: 9x9 board videos).

Go is invariant under the 8 symmetries of the square (dihedral group D4) and, up to komi, under
swapping the colours. :func:`symmetry_clip` applies one symmetry to every frame of a clip (the
same one to all frames, so the video stays a legal game); it acts on the board region of rendered
frames, and because :mod:`videoworld.go.render` draws exactly symmetric tiles,
``symmetry_clip(render(grids), k) == render(symmetry_grid(grids, k))`` bit for bit.
:func:`swap_colours_grid` turns White-to-move positions into Black-to-move ones.
"""

from __future__ import annotations

import numpy as np
from einops import rearrange

from videoworld.go.board import Move
from videoworld.go.render import layout

NUM_SYMMETRIES = 8  # k = 4 * flip + rotations: k % 4 quarter turns, then a transpose if k >= 4


def _apply(arr: np.ndarray, k: int, axes: tuple[int, int]) -> np.ndarray:
    if not 0 <= k < NUM_SYMMETRIES:
        raise ValueError(f"symmetry index must be 0..7, got {k}")
    out = np.rot90(arr, k % 4, axes=axes)
    if k >= 4:
        out = np.swapaxes(out, *axes)
    return np.ascontiguousarray(out)


def symmetry_grid(grids: np.ndarray, k: int) -> np.ndarray:
    """Symmetry ``k`` of grids ``[..., N, N]`` (board coordinates, row 0 at the bottom)."""
    g = np.asarray(grids)
    return _apply(g, k, (g.ndim - 2, g.ndim - 1))


def symmetry_point(move: Move, k: int, board_size: int = 9) -> Move:
    """Where symmetry ``k`` sends a point (``None``, a pass, stays a pass)."""
    if move is None:
        return None
    onehot = np.zeros((board_size, board_size), np.int8)
    onehot[move] = 1
    r, c = np.argwhere(symmetry_grid(onehot, k))[0]
    return int(r), int(c)


def symmetry_frames(frames: np.ndarray, k: int, board_size: int = 9) -> np.ndarray:
    """Symmetry ``k`` of rendered frames ``[..., S, S, 3]``, applied to their board region.

    The image rows run top to bottom while board rows run bottom to top; a symmetry of the image
    region is conjugate to one of the board, so the same ``k`` is mapped through a vertical flip.
    """
    frames = np.asarray(frames)
    s = frames.shape[-2]
    cell, off = layout(s, board_size)
    span = slice(off, off + cell * board_size)
    out = frames.copy()
    region = frames[..., span, span, :][..., ::-1, :, :]  # to board orientation (row 0 bottom)
    axes = (region.ndim - 3, region.ndim - 2)
    out[..., span, span, :] = _apply(region, k, axes)[..., ::-1, :, :]
    return out


def symmetry_clip(clip: np.ndarray, k: int, board_size: int = 9) -> np.ndarray:
    """Symmetry ``k`` of a tiled clip ``[S, T*S, 3]`` (the ``frames.png`` layout) or of a frame
    stack ``[T, S, S, 3]``; the result has the same layout."""
    clip = np.asarray(clip)
    if clip.ndim == 4:
        return symmetry_frames(clip, k, board_size)
    s = clip.shape[0]
    if clip.ndim != 3 or clip.shape[1] % s:
        raise ValueError(f"clip must be [S, T*S, 3] or [T, S, S, 3], got {clip.shape}")
    stack = rearrange(clip, "h (t w) c -> t h w c", w=s)
    return rearrange(symmetry_frames(stack, k, board_size), "t h w c -> h (t w) c")


def random_symmetry_clip(
    clip: np.ndarray, rng: np.random.Generator | None = None, board_size: int = 9
) -> tuple[np.ndarray, int]:
    """A uniformly random symmetry of a clip and its index (for data modules)."""
    rng = rng if rng is not None else np.random.default_rng()
    k = int(rng.integers(NUM_SYMMETRIES))
    return symmetry_clip(clip, k, board_size), k


def swap_colours_grid(grids: np.ndarray) -> np.ndarray:
    """Black stones become white and vice versa (``[..., N, N]`` grids of 0/1/2)."""
    g = np.asarray(grids)
    out = g.copy()
    out[g == 1] = 2
    out[g == 2] = 1
    return out
