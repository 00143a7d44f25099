"""Board renderer and exact reader of Video-GoBench frames (paper Sec. 3: Go as board video).

The paper renders each position as a board image (256x256 in the release). :class:`BoardRenderer`
draws wood, grid lines, star points and black/white stones at any image size (64 px for the CPU
default, 256 px for the paper tier). Every point of the board owns a square tile; the three tiles
of each point (empty, black, white) are precomputed with integer arithmetic, so a frame is one
gather of tiles (thousands of frames per second on one core), the images are deterministic, and
the drawing is exactly symmetric under the 8 board symmetries. A tile has an odd number of pixels
(1-px lines through its centre pixel), except when the board fills the image exactly
(``image_size = board_size * cell``, e.g. 72 px = 9 x 8): then the tiles are the cells of a
token grid (8-px tokens, one per point), and the lines are 2 px wide about the tile's centre.

:func:`read_board` is the exact inverse: each tile is classified as the nearest of its three
candidates (L2), which is exact on rendered frames and degrades gracefully on reconstructions.
It is the measuring stick for the tokenizer and the non-learned move reader of the release.
"""

from __future__ import annotations

import functools

import numpy as np
from einops import rearrange

from videoworld.go.board import Board, Move

WOOD = (214, 172, 98)
LINE = (70, 48, 20)
BLACK_STONE = (22, 22, 22)
WHITE_STONE = (242, 242, 236)
WHITE_EDGE = (120, 120, 115)
STONE_RADIUS = 0.46  # of the point spacing
STAR_RADIUS = 0.12
INNER = 0.3  # the reader averages the central (2 * INNER) part of each tile
CHUNK_BYTES = 1 << 20  # bytes of frames per vectorised step (keeps intermediates in cache)
SUPERSAMPLE = 5  # odd, so sub-pixel samples are symmetric about a pixel centre


def star_points(n: int) -> list[tuple[int, int]]:
    """Hoshi of an ``n`` x ``n`` board (9x9: the 3-3 points and tengen)."""
    if n < 7:
        return []
    edge = 2 if n < 13 else 3
    lines = [edge, n - 1 - edge]
    pts = [(r, c) for r in lines for c in lines]
    if n % 2 == 1:
        mid = n // 2
        pts.append((mid, mid))
        if n >= 19:
            pts += [(mid, edge), (mid, n - 1 - edge), (edge, mid), (n - 1 - edge, mid)]
    return pts


def layout(image_size: int, board_size: int = 9) -> tuple[int, int]:
    """``(cell, offset)``: the tile size in pixels and the board's top-left offset. The tile is
    odd unless the board fills the image exactly (then tiles align with a token grid)."""
    cell = image_size // board_size
    if cell % 2 == 0 and cell * board_size != image_size:
        cell -= 1
    if cell < 5:
        raise ValueError(
            f"image_size {image_size} is too small for a {board_size}x{board_size} board: "
            f"use at least {5 * board_size} px"
        )
    return cell, (image_size - cell * board_size) // 2


def _disc_coverage(cell: int, radius: float) -> np.ndarray:
    """Integer count (0..SUPERSAMPLE**2) of sub-pixel samples inside a disc centred in a tile."""
    k = SUPERSAMPLE
    sub = (np.arange(cell * k) - (cell * k - 1) / 2) / k  # symmetric about 0
    d2 = sub[:, None] ** 2 + sub[None, :] ** 2
    inside = (d2 <= radius * radius).astype(np.int32)
    return inside.reshape(cell, k, cell, k).sum(axis=(1, 3))


def _blend(base: np.ndarray, colour: tuple[int, int, int], cover: np.ndarray) -> np.ndarray:
    """Integer alpha blend: ``cover`` counts out of SUPERSAMPLE**2."""
    total = SUPERSAMPLE * SUPERSAMPLE
    col = np.array(colour, dtype=np.int32)
    out = (
        base.astype(np.int32) * (total - cover[..., None]) + col * cover[..., None] + total // 2
    ) // total
    return out.astype(np.uint8)


class BoardRenderer:
    """Renders ``board_size`` x ``board_size`` grids (0 empty, 1 black, 2 white; row 0 at the
    bottom, as in :mod:`videoworld.go.board`) to uint8 RGB images ``[S, S, 3]`` and reads them
    back (paper Sec. 3, Video-GoBench frames)."""

    def __init__(self, image_size: int = 64, board_size: int = 9) -> None:
        self.image_size = image_size
        self.board_size = board_size
        self.cell, self.offset = layout(image_size, board_size)
        self.chunk = max(1, CHUNK_BYTES // (image_size * image_size * 3))  # frames per step
        self.tiles = self._make_tiles()  # [3, N, N, cell, cell, 3], image row order
        self.background = np.empty((image_size, image_size, 3), np.uint8)
        self.background[:] = WOOD
        empty = rearrange(self.tiles[0], "r c h w ch -> (r h) (c w) ch")
        self._put(self.background, empty)
        self._rows = np.arange(board_size)[:, None]
        self._cols = np.arange(board_size)[None, :]
        half = max(1, int(self.cell * INNER))
        self._inner = (self.cell // 2 - half, self.cell // 2 + half + 1, max(1, half // 3))
        self._means = np.stack(
            [  # [3, N, N, 3]: candidate features of every point
                self._features(rearrange(t, "r c h w ch -> 1 (r h) (c w) ch"))[0]
                for t in self.tiles
            ]
        )

    @property
    def region(self) -> tuple[slice, slice]:
        """The board's pixel rows and columns inside the image."""
        span = slice(self.offset, self.offset + self.cell * self.board_size)
        return span, span

    def _put(self, image: np.ndarray, board: np.ndarray) -> None:
        rs, cs = self.region
        image[..., rs, cs, :] = board

    def _make_tiles(self) -> np.ndarray:
        n, cell = self.board_size, self.cell
        # the line width has the tile's parity, so the line is centred and the tile symmetric
        width = max(1, cell // 14)
        width += (width - cell) % 2
        lo = (cell - width) // 2
        hi = lo + width
        stars = set(star_points(n))
        star = _disc_coverage(cell, STAR_RADIUS * cell + 0.5) > 0
        stone = _disc_coverage(cell, STONE_RADIUS * cell)
        edge = max(1.0, cell / 12)
        inner = _disc_coverage(cell, STONE_RADIUS * cell - edge)
        tiles = np.empty((3, n, n, cell, cell, 3), np.uint8)
        for i in range(n):  # image row i shows board row n-1-i
            r = n - 1 - i
            for c in range(n):
                t = np.empty((cell, cell, 3), np.uint8)
                t[:] = WOOD
                top, bottom = (lo if r == n - 1 else 0), (hi if r == 0 else cell)
                left, right = (lo if c == 0 else 0), (hi if c == n - 1 else cell)
                t[top:bottom, lo:hi] = LINE
                t[lo:hi, left:right] = LINE
                if (r, c) in stars:
                    t[star] = LINE
                tiles[0, i, c] = t
                tiles[1, i, c] = _blend(t, BLACK_STONE, stone)
                white = _blend(t, WHITE_EDGE, stone)
                tiles[2, i, c] = _blend(white, WHITE_STONE, inner)
        return tiles

    # ------------------------------------------------------------------ render
    def render(self, grid: np.ndarray) -> np.ndarray:
        """One frame ``[S, S, 3]`` uint8 of ``grid`` ``[N, N]``."""
        return self.render_many(np.asarray(grid)[None])[0]

    def render_many(self, grids: np.ndarray) -> np.ndarray:
        """Frames ``[B, S, S, 3]`` of grids ``[B, N, N]`` (one vectorised gather)."""
        grids = np.asarray(grids)
        if grids.ndim != 3 or grids.shape[1:] != (self.board_size, self.board_size):
            raise ValueError(
                f"grids must be [B, {self.board_size}, {self.board_size}], got {grids.shape}"
            )
        out = np.empty((len(grids), self.image_size, self.image_size, 3), np.uint8)
        out[:] = self.background
        rs, cs = self.region
        chunk = self.chunk
        for lo in range(0, len(grids), chunk):
            g = grids[lo : lo + chunk, ::-1].astype(np.intp)  # image rows run top to bottom
            board = self.tiles[g, self._rows, self._cols]  # [b, N, N, cell, cell, 3]
            out[lo : lo + chunk, rs, cs] = rearrange(board, "b r c h w ch -> b (r h) (c w) ch")
        return out

    # ------------------------------------------------------------------ read
    def read_many(self, frames: np.ndarray) -> np.ndarray:
        """Grids ``[B, N, N]`` int8 of frames ``[B, S, S, 3]``: per point, the candidate (empty,
        black, white) whose mean central colour is nearest."""
        frames = np.asarray(frames)
        s = self.image_size
        if frames.ndim != 4 or frames.shape[1:] != (s, s, 3):
            raise ValueError(f"frames must be [B, {s}, {s}, 3], got {frames.shape}")
        rs, cs = self.region
        out = np.empty((len(frames), self.board_size, self.board_size), np.int8)
        chunk = self.chunk
        for lo in range(0, len(frames), chunk):
            feats = self._features(frames[lo : lo + chunk, rs, cs])  # [b, N, N, 3]
            dist = ((feats[:, None] - self._means[None]) ** 2).sum(-1)  # [b, 3, N, N]
            out[lo : lo + chunk] = dist.argmin(1)[:, ::-1]
        return out

    def _features(self, board: np.ndarray) -> np.ndarray:
        """Mean colour of the central square of every tile (sampled on a grid of about 7x7
        pixels): ``[b, N, N, 3]`` float32."""
        a, b, step = self._inner
        tiles = rearrange(board, "b (r h) (c w) ch -> b r c h w ch", h=self.cell, w=self.cell)
        return tiles[:, :, :, a:b:step, a:b:step].mean(axis=(3, 4), dtype=np.float32)

    def read(self, frame: np.ndarray) -> np.ndarray:
        """Grid ``[N, N]`` of one frame."""
        return self.read_many(np.asarray(frame)[None])[0]


@functools.lru_cache(maxsize=8)
def get_renderer(image_size: int = 64, board_size: int = 9) -> BoardRenderer:
    """A cached renderer (building the tiles takes a few milliseconds)."""
    return BoardRenderer(image_size, board_size)


def render_board(grid: np.ndarray | Board, image_size: int = 64) -> np.ndarray:
    """Frame ``[S, S, 3]`` uint8 of a grid or :class:`Board`."""
    g = grid.grid if isinstance(grid, Board) else np.asarray(grid)
    return get_renderer(image_size, g.shape[0]).render(g)


def read_board(frame: np.ndarray, board_size: int = 9, to_move: str = "b") -> Board:
    """The :class:`Board` shown in a rendered frame (exact inverse of :func:`render_board`)."""
    frame = np.asarray(frame)
    grid = get_renderer(frame.shape[0], board_size).read(frame)
    return Board.from_grid(grid, to_move=to_move)


def move_between(before: np.ndarray, after: np.ndarray) -> Move | str:
    """The move that turned grid ``before`` into ``after``: a point, ``None`` (pass: no change)
    or ``"unknown"`` when no single new stone explains the change (the release's pixel-difference
    move reader, on grids)."""
    before, after = np.asarray(before), np.asarray(after)
    new = np.argwhere((before == 0) & (after != 0))
    if len(new) == 0:
        return None if np.array_equal(before, after) else "unknown"
    if len(new) > 1:
        return "unknown"
    return int(new[0][0]), int(new[0][1])


def benchmark(image_size: int = 64, frames: int = 5000, seed: int = 0) -> dict:
    """Frames per second of :meth:`BoardRenderer.render` (one frame per call, as an agent uses
    it), of :meth:`BoardRenderer.render_many` and :meth:`BoardRenderer.read_many` (batches of 256
    frames), on this process's core (the issue asks >= 2000 frames/s at 64 px)."""
    import time

    renderer = BoardRenderer(image_size)
    grids = np.random.default_rng(seed).integers(0, 3, (frames, 9, 9)).astype(np.int8)
    t = time.perf_counter()
    for g in grids:
        renderer.render(g)
    single = frames / (time.perf_counter() - t)
    batches = [grids[i : i + 256] for i in range(0, frames, 256)]  # a game's worth or so
    t_render = t_read = 0.0
    for b in batches:
        t = time.perf_counter()
        images = renderer.render_many(b)
        t_render += time.perf_counter() - t
        t = time.perf_counter()
        renderer.read_many(images)
        t_read += time.perf_counter() - t
    batched, read = frames / t_render, frames / t_read
    return {
        "image_size": image_size,
        "frames": frames,
        "render_fps": round(single),
        "render_many_fps": round(batched),
        "read_many_fps": round(read),
    }


def main(argv: list[str] | None = None) -> list[dict]:
    """``python -m videoworld.go.render --sizes 64 256``: print the renderer benchmark."""
    import argparse
    import json

    p = argparse.ArgumentParser(prog="go-render-benchmark", description=benchmark.__doc__)
    p.add_argument("--sizes", type=int, nargs="+", default=[64, 256])
    p.add_argument("--frames", type=int, default=5000)
    args = p.parse_args(argv)
    results = [benchmark(s, args.frames) for s in args.sizes]
    for r in results:
        print(json.dumps(r))
    return results


if __name__ == "__main__":
    main()
