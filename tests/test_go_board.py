"""Go rules (videoworld.go.board): captures, suicide, ko, superko, passes, area scoring, and
agreement with GNU Go's own legality on random play (paper Sec. 3, Video-GoBench)."""

from __future__ import annotations

import random

import numpy as np
import pytest
from sgfmill import common

from videoworld.go.board import Board, IllegalMove
from videoworld.go.gtp import EngineNotFound, GTPEngine, GTPError, find_binary


def place(rows: list[str], to_move: str = "b", **kw) -> Board:
    """Board from text rows, top row first ('X' black, 'O' white, '.' empty)."""
    n = len(rows)
    grid = np.zeros((n, n), np.int8)
    for i, row in enumerate(rows):
        for c, ch in enumerate(row.replace(" ", "")):
            grid[n - 1 - i, c] = {".": 0, "X": 1, "O": 2}[ch]
    return Board.from_grid(grid, to_move, **kw)


def test_single_and_group_capture():
    b = place([".....", ".....", ".....", "XO...", ".X..."])  # white (1,1) in atari
    assert b.play((1, 2)) == 0
    b.play(None, "w")
    assert b.play((2, 1)) == 1 and b.get((1, 1)) is None
    g = place(["XXX..", "OOO..", "XXX..", ".....", "....."])
    assert g.play((3, 3)) == 3 and not (g.grid == 2).any()


def test_suicide_forbidden_but_capture_allowed():
    b = place([".X...", "X....", ".....", ".....", "....."], to_move="w")
    assert not b.is_legal((4, 0))
    with pytest.raises(IllegalMove, match="suicide"):
        b.play((4, 0))
    assert b.get((4, 0)) is None and b.to_move == "w"
    # filling the last liberty is legal when it captures
    d = place([".XO..", "XO...", "O....", ".....", "....."], to_move="w")
    assert d.is_legal((4, 0)) and d.play((4, 0)) == 2


def test_simple_ko_and_release():
    b = place([".....", ".XO..", "X.XO.", ".XO..", "....."], to_move="w")
    assert b.play((2, 1)) == 1  # white captures at the ko
    assert b.ko == (2, 2) and not b.is_legal((2, 2))
    with pytest.raises(IllegalMove, match="ko"):
        b.play((2, 2))
    b.play((0, 4))  # black threat elsewhere
    b.play((0, 3))  # white answers
    assert b.is_legal((2, 2)) and b.play((2, 2)) == 1  # black may retake now


def test_capturing_two_is_not_ko():
    b = place(["XO...", ".XO..", "XO...", "O....", "....."], to_move="w")
    assert b.play((3, 0)) == 3 and b.ko is None


def test_superko_refuses_a_repeated_position():
    k = place([".....", ".XO..", "X.XO.", ".XO..", "....."], to_move="w", superko=True)
    plain = k.copy()
    plain.superko = False
    plain.play((2, 1))
    k._history.add(plain.grid.tobytes())  # as if that whole-board position had occurred before
    assert not k.is_legal((2, 1))
    with pytest.raises(IllegalMove, match="superko"):
        k.play((2, 1))
    assert plain.moves and Board(5).is_legal((2, 1))


def test_passes_end_game_and_area_score():
    b = Board(5, komi=0.5)
    for m in [(0, 2), (0, 3), (1, 2), (1, 3), (2, 2), (2, 3), (3, 2), (3, 3), (4, 2), (4, 3)]:
        b.play(m)
    b.play(None)
    assert not b.is_over
    b.play(None)
    assert b.is_over and not b.is_legal((0, 0))
    assert b.area() == (15, 10) and b.score() == 4.5 and b.result() == "B+4.5"
    assert Board(9).result() == "W+7.5"


def test_from_moves_and_copy_are_independent():
    b = Board.from_moves([("b", (4, 4)), ("w", (3, 3))])
    c = b.copy()
    c.play((0, 0))
    assert b.get((0, 0)) is None and len(b.moves) == 2 and len(c.moves) == 3


@pytest.fixture
def gnugo() -> str:
    try:
        return find_binary("gnugo")
    except EngineNotFound as err:
        pytest.fail(f"{err} (the Go suite needs GNU Go; CI installs it with 'make setup')")


@pytest.mark.gnugo
def test_agrees_with_gnugo_legality_on_random_play(gnugo):
    rng = random.Random(3)
    played = checked = refused = 0
    with GTPEngine(f"{gnugo} --mode gtp --level 1", timeout=20) as eng:
        eng.setup(9, 7.5)
        board = Board(9)
        while played < 300:
            colour = board.to_move
            for p in board.points():  # GNU Go's legality of every point must equal ours
                ours = board.is_legal(p)
                theirs = eng.send(f"is_legal {colour} {common.format_vertex(p)}") == "1"
                assert ours == theirs, f"{colour} {p} ours={ours} gnugo={theirs}\n{board}"
                checked += 1
                if not ours and board.grid[p] == 0 and rng.random() < 0.3:
                    with pytest.raises(GTPError, match="illegal"):
                        eng.play(colour, common.format_vertex(p))
                    refused += 1
            legal = board.legal_moves()
            move = rng.choice(legal) if legal and rng.random() > 0.03 else None
            board.play(move)
            eng.play(colour, "pass" if move is None else common.format_vertex(move))
            played += 1
            if board.is_over or len(board.moves) > 160:
                stones = eng.send("list_stones black").upper().split()
                assert sorted(stones) == sorted(
                    common.format_vertex(p) for p in board.points() if board.get(p) == "b"
                )
                eng.send("clear_board")
                board = Board(9)
    assert checked > 10_000 and refused > 0


def test_last_point_is_the_last_stone_played():
    board = Board(9)
    assert board.last_point is None
    board.play((4, 4))
    board.play((2, 6))
    assert board.last_point == (2, 6) and board.copy().last_point == (2, 6)
    board.play(None)
    assert board.last_point is None  # a pass
