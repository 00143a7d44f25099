"""The arena with real GNU Go: games finish, are scored, cross-checked and saved as SGF."""

from __future__ import annotations

import numpy as np
import pytest

from videoworld.evaluate.arena import play_game, run_arena, schedule, summarise
from videoworld.evaluate.players import RandomPlayer, from_vertex, to_vertex
from videoworld.go.board import Board
from videoworld.go.sgf_io import load_games

pytestmark = pytest.mark.gnugo


def test_vertex_round_trip():
    for move in [(0, 0), (8, 8), (2, 7), None]:
        assert from_vertex(to_vertex(move)) == move
    assert from_vertex("RESIGN") == "resign"


def test_random_player_is_legal_and_spares_its_eyes():
    board = Board(9)
    player = RandomPlayer(seed=3)
    for _ in range(60):
        move = player.genmove(board)
        assert move is None or board.is_legal(move)
        board.play(move)
        if board.is_over:
            break


def test_gnugo_beats_random_and_games_are_saved(tmp_path):
    jobs = schedule(
        {"kind": "random", "seed": 0}, [{"kind": "gtp", "level": 1, "seed": 0}], 2, sgf_dir=tmp_path
    )
    results = run_arena(jobs, workers=1, progress=False)
    assert [r.void for r in results] == [False, False]
    summary = summarise(results)
    assert summary["pairs"]["gnugo-l1 vs random"]["win_rate"] == 1.0
    assert all(r.referee_agrees for r in results)
    assert summary["pairs"]["gnugo-l1 vs random"]["referee_wins"] == 2  # the referee agrees
    assert summary["pairs"]["random vs gnugo-l1"]["referee_wins"] == 0
    games, report = load_games(tmp_path)
    assert len(games) == 2 and not report.malformed
    assert [len(g.moves) for g in games] == [len(r.moves) for r in results]


def test_forfeit_on_illegal_move():
    class Cheater(RandomPlayer):
        def genmove(self, board):
            return (4, 4) if board.grid[4, 4] else super().genmove(board)

    from videoworld.evaluate import arena

    arena._CACHE['{"kind": "cheat"}'] = Cheater(name="cheat")
    arena._CACHE['{"kind": "random", "seed": 1}'] = RandomPlayer(seed=1)
    r = play_game({"kind": "cheat"}, {"kind": "random", "seed": 1}, referee=None)
    arena._CACHE.clear()
    assert r.illegal_by in ("b", "w") and r.result.endswith("+F")


def test_dead_engine_voids_the_game():
    r = play_game(
        {"kind": "gtp", "command": "gnugo --mode gtp --no-such-flag", "name": "broken"},
        {"kind": "random"},
        referee=None,
    )
    assert r.void and r.reason


def test_move_scores_count_the_game_move_and_passes():
    """Game move % compares with the move the pixel reader sees between the real frames."""
    import torch

    from videoworld.evaluate.go_metrics import MoveScores
    from videoworld.go.render import get_renderer
    from videoworld.idm.reader import reader_moves

    board = Board(9)
    before = board.grid.copy()
    board.play((2, 3), "b")
    renderer = get_renderer(64)
    frames = torch.from_numpy(np.stack([renderer.render(before), renderer.render(board.grid)]))
    frames = frames.permute(0, 3, 1, 2).contiguous()
    assert reader_moves(frames[:1], frames[1:]).tolist() == [2 * 9 + 3]  # what eval reads
    assert reader_moves(frames[:1], frames[:1]).tolist() == [81]  # no change: a pass
    scores = MoveScores()
    oracle = {"best": "D7", "top_moves": [["D7", 10.0]]}
    empty = Board(9)
    scores.add(empty, (2, 3), oracle, played=(2, 3))
    scores.add(empty, None, oracle, played=(2, 3))
    scores.add(empty, (4, 4), oracle, played="unknown")
    out = scores.as_dict()
    assert out["game_move_positions"] == 2 and out["game_move_acc_pct"] == 50.0
    assert abs(out["pass_pct"] - 100 / 3) < 1e-9
