"""How an agent's arena games go, move by move (issue 8: why VideoWorld loses to random-legal).

Replays the games of one or more ``games.json`` files (written by the eval stage, e.g.
``runs/go/eval/games.json``) through our rules and counts, for the moves of ``--agent``:

- ``passes``: its passes (in games a pass means none of its candidates was a legal stone);
- ``capture chances`` / ``captures``: moves where an opponent group was in atari, and those of
  them that took it;
- ``own group in atari`` / ``saved``: moves where one of its groups had one liberty, and those
  where that group has more than one liberty (or is gone into a larger living one) afterwards;
- ``self-atari``: stones it played whose group then has one liberty;
- ``fills own eye``: stones played on a single-point eye of its own;
- ``stones lost``: its stones captured by the opponent over the games.

Only the recorded moves are read; nothing is recomputed by a model. Run after an eval::

    .venv/bin/python -m benchmarks.go_tactics runs/go/eval/games.json [--opponent random]
        [--plies 0 40]
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path

from videoworld.evaluate.players import from_vertex, own_eye
from videoworld.go.board import BLACK, WHITE, Board, other


def _code(colour: str) -> int:
    return BLACK if colour == "b" else WHITE


def groups_in_atari(board: Board, colour: str) -> list[tuple[set, set]]:
    """``(stones, liberties)`` of every ``colour`` group with exactly one liberty."""
    seen: set = set()
    out = []
    for p in board.points():
        if int(board.grid[p]) == _code(colour) and p not in seen:
            stones, libs = board.group(p)
            seen |= stones
            if len(libs) == 1:
                out.append((stones, libs))
    return out


def game_counts(game: dict, agent: str, plies: tuple[int, int] = (0, 10**6)) -> Counter:
    """The counts of the module docstring for ``agent``'s moves in one recorded game, for its
    moves at plies ``plies[0] <= ply < plies[1]`` (0 = the first move)."""
    me = "b" if game["black"] == agent else "w"
    board, c = Board(9, komi=7.5), Counter(games=1)
    for ply, vertex in enumerate(game["moves"]):
        colour = "b" if ply % 2 == 0 else "w"
        move = from_vertex(vertex)
        if colour == me and plies[0] <= ply < plies[1]:
            c["moves"] += 1
            if move is None:
                c["passes"] += 1
            else:
                theirs, mine = groups_in_atari(board, other(me)), groups_in_atari(board, me)
                c["capture chances"] += bool(theirs)
                c["captures"] += any(move in libs for _, libs in theirs)
                c["own group in atari"] += bool(mine)
                c["fills own eye"] += own_eye(board, move, me)
                after = board.copy()
                after.play(move, colour)
                c["self-atari"] += len(after.group(move)[1]) == 1
                if mine:  # the first of its groups in atari: still on the board, and out of it?
                    point = next(iter(mine[0][0]))
                    c["saved"] += after.grid[point] == _code(me) and len(after.group(point)[1]) > 1
        before = int((board.grid == _code(me)).sum())
        board.play(move, colour)
        if colour != me and plies[0] <= ply < plies[1]:
            c["stones lost"] += before - int((board.grid == _code(me)).sum())
    return c


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("games", type=Path, nargs="+", help="games.json files of eval runs")
    p.add_argument("--agent", default="videoworld", help="the player name to count")
    p.add_argument("--opponent", default=None, help="only games against this player")
    p.add_argument(
        "--plies",
        type=int,
        nargs=2,
        default=(0, 10**6),
        metavar=("FROM", "TO"),
        help="count only the moves at plies FROM <= ply < TO",
    )
    args = p.parse_args(argv)
    total = Counter()
    for path in args.games:
        if not path.is_file():
            raise SystemExit(
                f"{path} not found: run 'make eval' (it writes runs/go/eval/games.json)"
            )
        for game in json.loads(path.read_text()):
            players = {game["black"], game["white"]}
            if game.get("void") or args.agent not in players:
                continue
            if args.opponent and args.opponent not in players:
                continue
            total += game_counts(game, args.agent, tuple(args.plies))
    if not total:
        raise SystemExit(f"no non-void games of {args.agent!r} in {[str(g) for g in args.games]}")
    out = dict(total)
    moves = max(1, out.get("moves", 0))
    print(f"{args.agent}: {out.get('games', 0)} games, {moves} moves")
    for key in ("passes", "self-atari", "fills own eye"):
        print(f"  {key}: {out.get(key, 0)} ({100 * out.get(key, 0) / moves:.1f}% of its moves)")
    for hit, chance in (("captures", "capture chances"), ("saved", "own group in atari")):
        n = out.get(chance, 0)
        share = f"{100 * out.get(hit, 0) / n:.1f}%" if n else "n/a"
        print(f"  {hit}: {out.get(hit, 0)} of {n} {chance} ({share})")
    print(f"  stones lost: {out.get('stones lost', 0)}")
    return out


if __name__ == "__main__":
    main()
