"""GNU Go self-play through the recipe (data_recipes.go_selfplay) and oracle labels through
data_recipes.go_label, with the real engine at level 1 (paper Sec. 3 / supplement C)."""

from __future__ import annotations

import json

import pytest

from data_recipes import go_label, go_selfplay
from videoworld.go.gtp import EngineNotFound, find_binary
from videoworld.go.sgf_io import load_games


@pytest.fixture
def gnugo() -> str:
    try:
        return find_binary("gnugo")
    except EngineNotFound as err:
        pytest.fail(f"{err} (the Go suite needs GNU Go; CI installs it with 'make setup')")


@pytest.mark.gnugo
def test_selfplay_writes_resumable_legal_games_and_labels(gnugo, tmp_path):
    out = tmp_path / "games"
    args = [
        "--out",
        str(out),
        "--games",
        "2",
        "--levels",
        "1",
        "--workers",
        "1",
        "--random-opening",
        "3",
        "--max-moves",
        "120",
    ]
    manifest = go_selfplay.main(args)
    assert manifest["games_written"] == 2 and manifest["levels"] == [1]
    assert manifest["komi"] == 7.5 and "go_selfplay" in manifest["command"]
    names = sorted(p.name for p in out.glob("*.sgf"))
    assert names == ["game_000000.sgf", "game_000001.sgf"]
    games, report = load_games(out)  # replays every move through our rules
    assert len(games) == 2 and not report.malformed
    assert len({tuple(g.moves) for g in games}) == 2  # seeds differ per game
    assert all(g.result and 0 < len(g.moves) <= 120 for g in games)
    before = {p.name: p.stat().st_mtime_ns for p in out.glob("*.sgf")}
    go_selfplay.main(args[:3] + ["3"] + args[4:])  # resumes: one more game, others untouched
    assert len(list(out.glob("*.sgf"))) == 3
    assert all((out / n).stat().st_mtime_ns == t for n, t in before.items())

    labels = tmp_path / "labels.json"
    go_label.main(
        [
            "--games",
            str(out),
            "--out",
            str(labels),
            "--test-games",
            "1",
            "--min-move",
            "4",
            "--stride",
            "5",
            "--level",
            "1",
        ]
    )
    data = json.loads(labels.read_text())
    assert data["complete"] and data["test_game_ids"] == [0] and data["num_labels"] >= 1
    first = next(iter(data["labels"].values()))
    assert first["to_move"] == "b" and first["best"] and first["top_moves"][0][0]


@pytest.mark.gnugo
def test_selfplay_against_random_records_the_random_players_moves(gnugo, tmp_path):
    from sgfmill import sgf

    from videoworld.evaluate.players import RandomPlayer
    from videoworld.go.board import Board

    out = tmp_path / "vs_random"
    args = ["--out", str(out), "--games", "1", "--levels", "1", "--workers", "1"]
    manifest = go_selfplay.main(args + ["--seed", "7", "--opponent", "random", "--max-moves", "60"])
    assert manifest["opponent"] == "random" and manifest["opponent_colour"] == "w"
    root = sgf.Sgf_game.from_bytes((out / "game_000000.sgf").read_bytes()).get_root()
    assert root.get("PW") == "random" and root.get("PB") == "GNU Go level 1"
    assert "opponent=random" in root.get("GC")
    (game,), _ = load_games(out)
    # White's moves after the random opening are the seeded random player's, replayed here
    weak, board, white_moves = RandomPlayer(7), Board(9, komi=7.5), 0
    for ply, (colour, move) in enumerate(game.moves):
        if colour == "w" and ply >= 2:
            assert weak.genmove(board) == move, f"ply {ply}"
            white_moves += 1
        board.play(move, colour)
    assert white_moves >= 10
    with pytest.raises(SystemExit, match="not known"):
        go_selfplay.generate(tmp_path / "x", games=1, opponent="gnugo")
