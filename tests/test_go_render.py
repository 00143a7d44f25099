"""Renderer and reader (videoworld.go.render) and clip augmentations (videoworld.go.augment):
read_board is the exact inverse of the renderer on 10k random positions at 64 and 256 px, and
the 8 symmetries of rendered clips equal the renders of the transformed boards (paper Sec. 3)."""

from __future__ import annotations

import numpy as np
import pytest

from videoworld.go.augment import (
    NUM_SYMMETRIES,
    random_symmetry_clip,
    swap_colours_grid,
    symmetry_clip,
    symmetry_grid,
    symmetry_point,
)
from videoworld.go.board import Board
from videoworld.go.render import BoardRenderer, get_renderer, move_between, read_board, render_board


@pytest.mark.parametrize("size", [64, 72, 256])
def test_reader_inverts_renderer_on_10k_positions(size):
    rng = np.random.default_rng(size)
    renderer = get_renderer(size)
    for _ in range(10 if size == 64 else 20):  # 10k positions in chunks (256 px frames are big)
        grids = rng.integers(0, 3, (10_000 // (10 if size == 64 else 20), 9, 9)).astype(np.int8)
        frames = renderer.render_many(grids)
        assert frames.shape[1:] == (size, size, 3) and frames.dtype == np.uint8
        assert np.array_equal(renderer.read_many(frames), grids)


def test_render_is_deterministic_and_read_board_returns_a_board():
    board = Board.from_moves([("b", (4, 4)), ("w", (2, 6)), ("b", (0, 0))])
    a, b = render_board(board, 64), BoardRenderer(64).render(board.grid)
    assert np.array_equal(a, b) and a.shape == (64, 64, 3)
    back = read_board(a)
    assert isinstance(back, Board) and np.array_equal(back.grid, board.grid)
    assert read_board(render_board(board, 256)).get((2, 6)) == "w"
    # image top is board row 8: the black stone at A1 is in the bottom-left tile
    r = get_renderer(64)
    cell = r.cell
    assert a[(8 * cell) + cell // 2, cell // 2].max() < 60
    with pytest.raises(ValueError, match="too small"):
        BoardRenderer(30)


def test_board_filling_the_image_aligns_tiles_with_tokens():
    # 72 px = 9 points x 8 px: one 8-px patch per point, so a move changes exactly one patch
    r = get_renderer(72)
    assert (r.cell, r.offset) == (8, 0)
    assert (get_renderer(64).cell, get_renderer(64).offset) == (7, 0)  # odd tiles otherwise
    assert (get_renderer(256).cell, get_renderer(256).offset) == (27, 6)
    before = Board.from_moves([("b", (4, 4)), ("w", (2, 6))])
    after = Board.from_moves([("b", (4, 4)), ("w", (2, 6)), ("b", (7, 1))])
    diff = (r.render(before.grid) != r.render(after.grid)).any(-1)
    changed = np.argwhere(diff.reshape(9, 8, 9, 8).any(axis=(1, 3)))
    assert changed.tolist() == [[8 - 7, 1]]  # image row 1 is board row 7


def test_reader_tolerates_noise():
    rng = np.random.default_rng(1)
    grids = rng.integers(0, 3, (200, 9, 9)).astype(np.int8)
    r = get_renderer(64)
    noisy = np.clip(r.render_many(grids) + rng.normal(0, 30, (200, 64, 64, 3)), 0, 255)
    assert np.array_equal(r.read_many(noisy.astype(np.uint8)), grids)


@pytest.mark.parametrize("size", [64, 72, 256])
def test_symmetries_of_clips_are_exact(size):
    rng = np.random.default_rng(2)
    grids = rng.integers(0, 3, (6, 9, 9)).astype(np.int8)
    r = get_renderer(size)
    clip = np.concatenate(list(r.render_many(grids)), axis=1)  # frames.png layout
    seen = set()
    for k in range(NUM_SYMMETRIES):
        want = np.concatenate(list(r.render_many(symmetry_grid(grids, k))), axis=1)
        assert np.array_equal(symmetry_clip(clip, k), want)
        seen.add(symmetry_point((0, 1), k))
    assert len(seen) == 8
    out, k = random_symmetry_clip(clip, np.random.default_rng(0))
    assert out.shape == clip.shape and 0 <= k < 8


def test_colour_swap_and_move_between():
    g = np.zeros((9, 9), np.int8)
    g[4, 4], g[0, 1] = 1, 2
    s = swap_colours_grid(g)
    assert s[4, 4] == 2 and s[0, 1] == 1 and (swap_colours_grid(s) == g).all()
    after = g.copy()
    after[3, 3] = 2
    assert move_between(g, after) == (3, 3) and move_between(g, g) is None
    after[4, 4] = 0
    assert move_between(g, after) == (3, 3)  # a capture does not hide the new stone
    after[5, 5] = 1
    assert move_between(g, after) == "unknown"
