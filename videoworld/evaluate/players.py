"""Players for the Go arena (paper Sec. 5.1: matches against engines and baselines).

A player answers ``genmove(board) -> move`` for the side to move of a :class:`Board` and is told
every move with ``observe(colour, move)``. Players are built from picklable specs
(:func:`make_player`) so arena games can run in worker processes:

- ``{"kind": "random", "seed": 0}``: a uniformly random legal move that does not fill one of its
  own single-point eyes; passes when no such move is left (the random-legal baseline).
- ``{"kind": "gtp", "command": "gnugo --mode gtp --level {level} --seed {seed}", "level": 1}``:
  any GTP engine (GNU Go by default; KataGo by changing ``command``).
- ``{"kind": "videoworld", ...}``: the trained agent (:mod:`videoworld.evaluate.agent`).
"""

from __future__ import annotations

import importlib
import random
from typing import Any, Protocol

from sgfmill import common

from videoworld.go.board import EMPTY, Board, Move
from videoworld.go.gtp import DEFAULT_GNUGO, GTPEngine


def to_vertex(move: Move) -> str:
    return "pass" if move is None else common.format_vertex(move)


def from_vertex(vertex: str, size: int = 9) -> Move | str:
    """A GTP vertex as a move; ``"resign"`` stays a string. Raises ValueError on nonsense."""
    v = vertex.strip().lower()
    if v == "resign":
        return "resign"
    return common.move_from_vertex(v, size)


class Player(Protocol):
    name: str

    def reset(self, size: int, komi: float) -> None: ...
    def genmove(self, board: Board) -> Move | str: ...
    def observe(self, colour: str, move: Move) -> None: ...
    def close(self) -> None: ...


def own_eye(board: Board, point: tuple[int, int], colour: str) -> bool:
    """A single empty point whose every neighbour is ``colour`` (filling it is pointless)."""
    code = 1 if colour == "b" else 2
    return all(int(board.grid[n]) == code for n in board.neighbours(point))


class RandomPlayer:
    """Uniformly random legal moves, never filling its own single-point eyes."""

    def __init__(self, seed: int = 0, name: str = "random") -> None:
        self.name = name
        self.rng = random.Random(seed)

    def reset(self, size: int, komi: float) -> None:
        pass

    def genmove(self, board: Board) -> Move:
        points = [p for p in board.points() if board.grid[p] == EMPTY]
        self.rng.shuffle(points)
        for p in points:
            if not own_eye(board, p, board.to_move) and board.is_legal(p):
                return p
        return None

    def observe(self, colour: str, move: Move) -> None:
        pass

    def close(self) -> None:
        pass


class GTPPlayer:
    """An external engine over GTP; its own moves are played by ``genmove``, others by ``play``."""

    def __init__(
        self,
        command: str = DEFAULT_GNUGO,
        level: int = 1,
        seed: int = 0,
        name: str | None = None,
        timeout: float = 60.0,
    ) -> None:
        self.engine = GTPEngine(command, level=level, seed=seed, timeout=timeout)
        self.name = name or (f"gnugo-l{level}" if "gnugo" in command else command.split()[0])
        self.size = 9

    def reset(self, size: int, komi: float) -> None:
        self.size = size
        self.engine.setup(size, komi)

    def genmove(self, board: Board) -> Move | str:
        return from_vertex(self.engine.genmove(board.to_move), self.size)

    def observe(self, colour: str, move: Move) -> None:
        self.engine.play(colour, to_vertex(move))

    def final_score(self) -> str:
        return self.engine.send("final_score")

    def close(self) -> None:
        self.engine.close()


def make_player(spec: dict[str, Any]) -> Player:
    """Build a player from a spec dict (see the module docstring)."""
    spec = dict(spec)
    kind = spec.pop("kind", None)
    if kind == "random":
        return RandomPlayer(**spec)
    if kind == "gtp":
        return GTPPlayer(**spec)
    if kind == "videoworld":
        agent = importlib.import_module("videoworld.evaluate.agent")
        return agent.VideoWorldPlayer(**spec)
    raise ValueError(f"unknown player kind {kind!r}: use 'random', 'gtp' or 'videoworld'")
