"""``videoworld gtp``: every listed command, malformed input, illegal moves, a real game."""

from __future__ import annotations

import sys

import pytest

from videoworld.evaluate.arena import play_game
from videoworld.evaluate.gtp_server import COMMANDS, GTPServer
from videoworld.evaluate.players import RandomPlayer


@pytest.fixture
def server():
    return GTPServer(RandomPlayer(seed=0), log=lambda m: None)


def ask(server, line):
    reply, _ = server.handle(line)
    assert reply.endswith("\n\n"), repr(reply)
    return reply[0], reply[1:].strip()


def test_every_listed_command_answers(server):
    assert ask(server, "protocol_version") == ("=", "2")
    assert ask(server, "name") == ("=", "videoworld")
    assert ask(server, "version")[0] == "="
    assert ask(server, "list_commands")[1].split() == list(COMMANDS)
    for cmd in COMMANDS:
        assert ask(server, f"known_command {cmd}") == ("=", "true")
    assert ask(server, "known_command fly") == ("=", "false")
    assert ask(server, "boardsize 9")[0] == "="
    assert ask(server, "clear_board")[0] == "="
    assert ask(server, "komi 6.5")[0] == "=" and server.komi == 6.5
    assert ask(server, "play black C3")[0] == "="
    sign, vertex = ask(server, "genmove white")
    assert sign == "=" and server.board.get((2, 2)) == "b" and len(server.board.moves) == 2
    sign, _ = ask(server, "reg_genmove b")
    assert sign == "=" and len(server.board.moves) == 2  # reg_genmove does not play
    assert ask(server, "undo")[0] == "=" and len(server.board.moves) == 1
    assert "X" in ask(server, "showboard")[1]
    assert ask(server, "final_score")[1].startswith(("B+", "W+", "0"))
    reply, done = server.handle("quit")
    assert reply.startswith("=") and done


def test_ids_comments_and_malformed_lines(server):
    assert server.handle("")[0] == "" and server.handle("# just a comment")[0] == ""
    assert server.handle("12 name")[0] == "=12 videoworld\n\n"
    assert server.handle("13 fly away")[0].startswith("?13 unknown command")
    for bad in [
        "play",
        "play b",
        "play purple C3",
        "play b Z99",
        "boardsize x",
        "komi",
        "genmove",
        "known_command",
        "boardsize 19",
        "undo",
    ]:
        sign, msg = ask(server, bad)
        assert sign == "?" and msg, bad
    assert ask(server, "name") == ("=", "videoworld")  # still alive


def test_illegal_play_rejected(server):
    assert ask(server, "play b E5")[0] == "="
    sign, msg = ask(server, "play w E5")
    assert sign == "?" and "illegal" in msg
    # simple ko: set up a ko shape and try an immediate recapture
    server.handle("clear_board")
    for line in [
        "play b D5",
        "play w E5",
        "play b E6",
        "play w F6",
        "play b E4",
        "play w F4",
        "play b pass",
        "play w G5",
        "play b F5",
    ]:
        assert ask(server, line)[0] == "=", line
    assert server.board.get((4, 4)) is None  # black took the white stone at E5
    sign, msg = ask(server, "play w E5")  # the immediate retake
    assert sign == "?" and "ko" in msg


@pytest.mark.gnugo
def test_engine_plays_a_real_game_against_gnugo():
    """Our engine as a subprocess, driven over GTP by the arena against GNU Go level 1."""
    ours = {
        "kind": "gtp",
        "command": f"{sys.executable} -m videoworld.cli gtp --player random",
        "name": "videoworld-gtp",
    }
    result = play_game(ours, {"kind": "gtp", "level": 1, "seed": 0}, referee=None, max_moves=60)
    assert not result.void, result.reason
    assert len(result.moves) >= 20 and result.illegal_by is None
