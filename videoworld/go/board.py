"""Go rules for Video-GoBench (paper Sec. 3 / supplement C: 9x9 Go learned from board videos).

sgfmill gives SGF parsing and coordinates but its ``Board.play`` enforces neither ko nor suicide;
this module is the legality oracle used everywhere in the project: captures, suicide forbidden,
simple ko (positional superko as an option), passes (two consecutive passes end the game) and
area scoring with komi (default 7.5, so GNU Go never reports a draw).

Coordinates follow sgfmill: a point is ``(row, col)`` with row 0 the bottom line ("A1" is
``(0, 0)``); a pass is ``None``. Colours are ``"b"`` / ``"w"``; the grid stores 0 empty,
1 black, 2 white.
"""

from __future__ import annotations

import functools
from collections.abc import Iterable, Iterator

import numpy as np

EMPTY, BLACK, WHITE = 0, 1, 2
COLOUR_CODE = {"b": BLACK, "w": WHITE}
CODE_COLOUR = {BLACK: "b", WHITE: "w"}
DEFAULT_KOMI = 7.5

Point = tuple[int, int]
Move = Point | None


class IllegalMove(ValueError):
    """A move that the rules forbid (occupied point, suicide, ko, superko, game over)."""


@functools.lru_cache(maxsize=32)
def _neighbour_table(size: int) -> list[list[list[Point]]]:
    """``table[r][c]``: the on-board orthogonal neighbours of ``(r, c)`` (shared, read-only)."""
    steps = ((1, 0), (-1, 0), (0, 1), (0, -1))
    return [
        [
            [(r + dr, c + dc) for dr, dc in steps if 0 <= r + dr < size and 0 <= c + dc < size]
            for c in range(size)
        ]
        for r in range(size)
    ]


def other(colour: str) -> str:
    """The opponent of ``"b"`` / ``"w"``."""
    return "w" if colour == "b" else "b"


class Board:
    """A Go position with the side to move, ko state and pass count (paper Sec. 3, Video-GoBench).

    ``play(move)`` applies a move for the side to move and raises :class:`IllegalMove` when the
    rules forbid it; ``is_legal`` asks without playing. With ``superko=True`` a move may not
    recreate any earlier whole-board position (positional superko); otherwise only the simple ko
    rule applies (no immediate recapture of a single stone).
    """

    def __init__(self, size: int = 9, komi: float = DEFAULT_KOMI, superko: bool = False) -> None:
        if not 2 <= size <= 25:
            raise ValueError(f"board size {size} out of range: use 2..25 (Video-GoBench uses 9)")
        self.size = size
        self.komi = float(komi)
        self.superko = superko
        self.grid = np.zeros((size, size), dtype=np.int8)
        self.to_move = "b"
        self.ko: Point | None = None
        self.passes = 0
        self.moves: list[tuple[str, Move]] = []
        self._history: set[bytes] = {self.grid.tobytes()}
        self._nbrs = _neighbour_table(size)

    # ----------------------------------------------------------------- construction
    @classmethod
    def from_grid(
        cls, grid: np.ndarray, to_move: str = "b", komi: float = DEFAULT_KOMI, superko: bool = False
    ) -> Board:
        """A board holding ``grid`` (0/1/2, row 0 at the bottom) with ``to_move`` to play."""
        grid = np.asarray(grid)
        if grid.ndim != 2 or grid.shape[0] != grid.shape[1]:
            raise ValueError(f"grid must be square 2-D, got shape {grid.shape}")
        board = cls(grid.shape[0], komi=komi, superko=superko)
        board.grid = grid.astype(np.int8).copy()
        board.to_move = to_move
        board._history = {board.grid.tobytes()}
        return board

    @classmethod
    def from_moves(
        cls,
        moves: Iterable[tuple[str, Move]],
        size: int = 9,
        komi: float = DEFAULT_KOMI,
        superko: bool = False,
    ) -> Board:
        """Replay ``(colour, move)`` pairs from the empty board (raises on an illegal move)."""
        board = cls(size, komi=komi, superko=superko)
        for colour, move in moves:
            board.play(move, colour)
        return board

    def copy(self) -> Board:
        new = type(self).__new__(type(self))
        new.__dict__.update(self.__dict__)
        new.grid = self.grid.copy()
        new.moves = list(self.moves)
        new._history = set(self._history)
        return new

    # ----------------------------------------------------------------- queries
    @property
    def is_over(self) -> bool:
        """Two consecutive passes end the game."""
        return self.passes >= 2

    @property
    def last_point(self) -> Point | None:
        """The point of the last move, or ``None`` when it was a pass or nothing was played."""
        return self.moves[-1][1] if self.moves else None

    def get(self, point: Point) -> str | None:
        """``"b"``, ``"w"`` or ``None`` at ``point``."""
        return CODE_COLOUR.get(int(self.grid[point]))

    def key(self) -> bytes:
        """Hashable whole-board state (stones only), used for superko and statistics."""
        return self.grid.tobytes()

    def neighbours(self, point: Point) -> list[Point]:
        return self._nbrs[point[0]][point[1]]

    def group(self, point: Point) -> tuple[set[Point], set[Point]]:
        """The chain containing ``point`` and its liberties."""
        grid, code = self.grid, self.grid[point]
        stones, libs, todo = {point}, set(), [point]
        while todo:
            p = todo.pop()
            for q in self._nbrs[p[0]][p[1]]:
                v = grid[q]
                if v == EMPTY:
                    libs.add(q)
                elif v == code and q not in stones:
                    stones.add(q)
                    todo.append(q)
        return stones, libs

    # ----------------------------------------------------------------- moves
    def _try(self, point: Point, code: int) -> tuple[np.ndarray, int, Point | None]:
        """Grid after ``code`` plays at ``point`` (captures applied), stones captured, new ko.

        Raises :class:`IllegalMove` for an occupied point or suicide (ko is checked by callers).
        """
        if not (0 <= point[0] < self.size and 0 <= point[1] < self.size):
            raise IllegalMove(f"point {point} is off the {self.size}x{self.size} board")
        if self.grid[point] != EMPTY:
            raise IllegalMove(f"point {point} is occupied")
        saved = self.grid
        self.grid = grid = saved.copy()
        try:
            grid[point] = code
            opp = 3 - code
            captured: list[Point] = []
            for q in self._nbrs[point[0]][point[1]]:
                if grid[q] == opp:
                    stones, libs = self.group(q)
                    if not libs:
                        captured.extend(stones)
                        for s in stones:
                            grid[s] = EMPTY
            own, libs = self.group(point)
            if not libs:
                raise IllegalMove(f"point {point} is suicide")
            ko = None
            if len(captured) == 1 and len(own) == 1 and len(libs) == 1:
                ko = captured[0]
        finally:
            self.grid = saved
        return grid, len(set(captured)), ko

    def is_legal(self, move: Move, colour: str | None = None) -> bool:
        """Whether ``colour`` (default: the side to move) may play ``move`` now."""
        try:
            self._check(move, colour or self.to_move)
        except IllegalMove:
            return False
        return True

    def _check(self, move: Move, colour: str) -> tuple[np.ndarray, int, Point | None] | None:
        if self.is_over:
            raise IllegalMove("the game is over (two consecutive passes)")
        if move is None:
            return None
        if colour == self.to_move and move == self.ko:
            raise IllegalMove(f"point {move} retakes a ko")
        grid, n_captured, ko = self._try(move, COLOUR_CODE[colour])
        if self.superko and grid.tobytes() in self._history:
            raise IllegalMove(f"point {move} repeats an earlier position (positional superko)")
        return grid, n_captured, ko

    def play(self, move: Move, colour: str | None = None) -> int:
        """Play ``move`` (``None`` = pass) for ``colour`` (default: the side to move).

        Returns the number of stones captured. Raises :class:`IllegalMove` if forbidden.
        """
        colour = colour or self.to_move
        if colour not in COLOUR_CODE:
            raise ValueError(f"colour must be 'b' or 'w', got {colour!r}")
        result = self._check(move, colour)
        if result is None:
            self.passes += 1
            self.ko = None
            n_captured = 0
        else:
            self.grid, n_captured, self.ko = result
            self.passes = 0
            self._history.add(self.grid.tobytes())
        self.moves.append((colour, move))
        self.to_move = other(colour)
        return n_captured

    def legal_moves(self, include_pass: bool = False) -> list[Move]:
        """All legal moves of the side to move (optionally with the pass)."""
        out: list[Move] = [p for p in self.points() if self.grid[p] == EMPTY and self.is_legal(p)]
        if include_pass and not self.is_over:
            out.append(None)
        return out

    def points(self) -> Iterator[Point]:
        for r in range(self.size):
            for c in range(self.size):
                yield (r, c)

    # ----------------------------------------------------------------- scoring
    def area(self) -> tuple[int, int]:
        """Area score (stones + empty regions bordered by one colour only) of Black and White.

        All stones on the board count as alive (Tromp-Taylor), so score finished games only.
        """
        counts = {BLACK: int((self.grid == BLACK).sum()), WHITE: int((self.grid == WHITE).sum())}
        seen: set[Point] = set()
        for p in self.points():
            if self.grid[p] != EMPTY or p in seen:
                continue
            region, borders, todo = {p}, set(), [p]
            while todo:
                q = todo.pop()
                for n in self._nbrs[q[0]][q[1]]:
                    v = int(self.grid[n])
                    if v == EMPTY and n not in region:
                        region.add(n)
                        todo.append(n)
                    elif v != EMPTY:
                        borders.add(v)
            seen |= region
            if len(borders) == 1:
                counts[borders.pop()] += len(region)
        return counts[BLACK], counts[WHITE]

    def score(self) -> float:
        """Black's area minus White's area minus komi (positive: Black wins)."""
        b, w = self.area()
        return b - w - self.komi

    def result(self) -> str:
        """SGF-style result of area scoring: ``"B+3.5"``, ``"W+0.5"`` or ``"0"`` (draw)."""
        s = self.score()
        if s == 0:
            return "0"
        return f"{'B' if s > 0 else 'W'}+{abs(s):g}"

    def __str__(self) -> str:
        rows = []
        for r in range(self.size - 1, -1, -1):
            rows.append(" ".join(".XO"[int(v)] for v in self.grid[r]))
        return "\n".join(rows)
