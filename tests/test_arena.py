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


def _hits(pattern: list[tuple[bool, bool, int]]) -> tuple[dict, dict]:
    """Two agents' hits over positions named p0, p1, ...: ``(a, b, count)`` runs."""
    a, b = {}, {}
    for hit_a, hit_b, count in pattern:
        for _ in range(count):
            key = f"p{len(a)}"
            a[key], b[key] = hit_a, hit_b
    return a, b


def test_paired_difference_counts_the_discordant_positions():
    from videoworld.evaluate.go_metrics import paired_difference

    a, b = _hits([(True, False, 10), (False, True, 4), (True, True, 20), (False, False, 66)])
    out = paired_difference(a, b)
    assert (out["positions"], out["a_only"], out["b_only"]) == (100, 10, 4)
    assert out["diff_pct"] == pytest.approx(6.0)
    half = 100 * 1.96 * ((0.14 - 0.06**2) / 100) ** 0.5  # paired proportions, by hand
    assert out["lo_pct"] == pytest.approx(6.0 - half) and out["hi_pct"] == pytest.approx(6.0 + half)
    # McNemar's exact test: P(X <= 4) for X ~ Binomial(14, 1/2), both tails
    assert out["p_value"] == pytest.approx(2 * (1 + 14 + 91 + 364 + 1001) / 2**14)
    back = paired_difference(b, a)
    assert back["diff_pct"] == pytest.approx(-6.0) and back["p_value"] == out["p_value"]
    # only the positions both agents saw count
    a["extra"] = True
    assert paired_difference(a, b)["positions"] == 100
    with pytest.raises(ValueError, match="no key in common"):
        paired_difference({"x": True}, {"y": False})


def test_move_scores_keep_each_positions_hit_under_its_key():
    from videoworld.evaluate.go_metrics import MoveScores

    best = to_vertex((2, 3))
    scores, oracle = MoveScores(), {"best": best, "top_moves": [[best, 10.0]]}
    scores.add(Board(9), (2, 3), oracle, key="g000001_p004")
    scores.add(Board(9), None, oracle, key="g000001_p006")
    scores.add(Board(9), (4, 4), oracle)  # no key: its index
    assert scores.hits == {"g000001_p004": True, "g000001_p006": False, "2": False}
    scores.add(Board(9), None, {"best": "PASS", "top_moves": []}, key="g000001_p040")
    out = scores.as_dict()  # the pass at the game's end counts, but not among the stones
    assert out["best_action_acc_pct"] == 50.0 and out["stone_positions"] == 3
    assert out["best_action_stone_pct"] == pytest.approx(100 / 3)


def test_move_scores_judge_the_chosen_move_and_keep_the_first_proposal():
    """Best-Action Acc and Action-Value score the move the agent plays; the legal rate, the
    pass rate and the first proposal's Best-Action Acc its first proposal."""
    from videoworld.evaluate.go_metrics import MoveScores

    board = Board(9)
    board.play((4, 4))  # White to move: (4, 4) is occupied
    best = to_vertex((2, 3))
    oracle = {"best": best, "top_moves": [[best, 10.0], [to_vertex((3, 3)), 5.0]]}
    scores = MoveScores()
    scores.add(board, None, oracle, key="pass", chosen=(2, 3))  # a pass resampled to the best
    scores.add(board, (4, 4), oracle, key="occupied", chosen=(3, 3))  # illegal, then a retry
    scores.add(board, (2, 3), oracle, key="first")  # played as proposed
    scores.add(board, (2, 3), oracle, key="lost", chosen=None)  # proposed, then passed
    out = scores.as_dict()
    assert out["legal_pct"] == 75.0 and out["pass_pct"] == 25.0
    assert out["best_action_acc_pct"] == 50.0 and out["best_action_first_pct"] == 50.0
    assert out["action_value_pct"] == pytest.approx(100 * (1 + 0.5 + 1 + 0) / 4)
    assert out["action_value_first_pct"] == pytest.approx(100 * (0 + 0 + 1 + 1) / 4)
    assert scores.hits == {"pass": True, "occupied": False, "first": True, "lost": False}
    assert scores.first_hits == {"pass": False, "occupied": False, "first": True, "lost": True}


def test_report_states_the_claim_and_each_floor():
    from videoworld.evaluate.go_metrics import paired_difference
    from videoworld.evaluate.report import claim_lines

    a, b = _hits([(True, False, 10), (False, True, 4), (True, True, 20), (False, False, 66)])
    results = {
        "offline": {"videoworld": {"legal_pct": 90.15}},
        "arena": {"pairs": {"videoworld vs random": {"games": 10, "wins": 0.0, "win_rate": 0.0}}},
        "claim": paired_difference(a, b),
    }
    text = "\n".join(claim_lines(results))
    assert "**+6.0 points**" in text and "only VideoWorld found the best move on 10" in text
    assert "McNemar's exact p = 0.180" in text and "The interval includes 0" in text
    assert "| VideoWorld legal first try >= 99% (offline) | 90.2% | **not met** |" in text
    assert "| 0 of 10 (0%) | **not met** |" in text
    assert "| +6.0 points | met (the interval includes 0) |" in text
    results["offline"]["videoworld"]["legal_pct"] = 99.5
    results["arena"]["pairs"]["videoworld vs random"].update(wins=10.0, win_rate=1.0)
    results["claim"] = paired_difference(*_hits([(True, False, 30), (False, False, 70)]))
    text = "\n".join(claim_lines(results))
    assert "**not met**" not in text and "The interval excludes 0. It covers" in text
    assert "McNemar's exact p < 0.001" in text and "disagree" not in text
    # 4 positions only VideoWorld found, none only video-only (session 38's 72-px chain):
    # Newcombe's lower bound is just above 0, McNemar's exact p = 0.125; the report says both
    results["claim"] = paired_difference(*_hits([(True, False, 4), (False, False, 717)]))
    text = "\n".join(claim_lines(results))
    assert "95% interval [+0.01, +1.1]" in text and "McNemar's exact p = 0.125" in text
    assert (
        "The interval excludes 0. McNemar's exact test does not reject equal rates at the 5% "
        "level, so with 4 discordant positions the two tests disagree: read the difference as "
        "uncertain. The interval covers" in text
    )
    assert "On the first proposals" not in text  # no first-proposal claim given
    results["claim_first"] = paired_difference(*_hits([(False, True, 15), (False, False, 706)]))
    text = "\n".join(claim_lines(results))
    first = "On the first proposals (the model's most likely move, pass included, before any retry)"
    assert f"{first} the difference is -2.1 points ([" in text and "p < 0.001)." in text
    assert claim_lines({}) == []


def test_gnugo_resignation_is_counted_against_it():
    """GNU Go 3.8 misjudges this 6-move line on 9x9 (it scores its E4-E6 wall dead, `estimate_score`
    W+56.6) and resigns as Black, at level 1 and 10 alike; the eval of session 36 met it twice.
    The game is the scripted White's win, and the summary names who resigned."""

    class Scripted(RandomPlayer):
        def genmove(self, board):
            moves = [from_vertex(v) for v in ("F5", "G5", "C5")]
            return moves[len(board.moves) // 2] if len(board.moves) < 6 else super().genmove(board)

    from videoworld.evaluate import arena
    from videoworld.evaluate.report import resigned

    arena._CACHE['{"kind": "scripted"}'] = Scripted(name="scripted")
    try:
        r = play_game(
            {"kind": "gtp", "level": 1, "seed": 0}, {"kind": "scripted"}, referee=None, game_id=7
        )
    finally:
        arena._CACHE.clear()
    assert r.moves == ["E5", "F5", "E6", "G5", "E4", "C5"], r.moves
    assert (r.winner, r.result) == ("w", "W+R")
    summary = summarise([r])
    assert summary["resignations"] == {"gnugo-l1": 1}
    assert summary["pairs"]["scripted vs gnugo-l1"]["wins"] == 1.0
    assert resigned(summary) == "1 game ended by resignation (gnugo-l1 resigned 1)"
    assert resigned(summarise([])) == "0 games ended by resignation"
