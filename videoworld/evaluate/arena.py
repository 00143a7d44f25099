"""The Go arena (paper Sec. 5.1, Table 1): matches between players, scored, saved, rated.

Each game is played on our own :class:`Board` (the rules oracle): a player's illegal move forfeits
the game (and is counted), ``resign`` loses, two passes or ``max_moves`` end it. Finished games
are scored by area scoring with komi; a GNU Go referee (``--chinese-rules``, area scoring too)
replays the moves and its ``final_score`` (which also removes stones it judges dead) is recorded
as a cross-check, disagreements on the winner counted. A crashed or hung engine voids that game;
the arena goes on and reports it. Games run in parallel worker processes, each game is written as
SGF, and Elo comes from :func:`videoworld.evaluate.elo.fit_elo` over all non-void games.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import time
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from videoworld.evaluate.players import Player, from_vertex, make_player, to_vertex
from videoworld.go.board import Board, IllegalMove
from videoworld.go.gtp import GTPEngine, GTPError
from videoworld.go.sgf_io import GameRecord, to_sgf

REFEREE = "gnugo --mode gtp --level 1 --chinese-rules"


@dataclass
class GameResult:
    game_id: int
    black: str
    white: str
    winner: str | None = None  # "b", "w", None (draw or void)
    result: str = ""  # SGF-style, e.g. "B+3.5", "W+R", "W+F" (forfeit)
    moves: list[str] = field(default_factory=list)
    void: bool = False
    reason: str = ""
    referee: str = ""  # GNU Go final_score, e.g. "B+4.5"
    referee_agrees: bool | None = None
    illegal_by: str | None = None
    first_try_illegal: dict[str, int] = field(default_factory=dict)  # per player name
    genmoves: dict[str, int] = field(default_factory=dict)
    seconds: float = 0.0

    def score_of(self, name: str) -> float:
        """1 win, 0.5 draw, 0 loss for the player called ``name``."""
        if self.winner is None:
            return 0.5
        side = "b" if name == self.black else "w"
        return 1.0 if self.winner == side else 0.0


_CACHE: dict[str, Player] = {}


def _player(spec: dict[str, Any]) -> Player:
    key = json.dumps(spec, sort_keys=True)
    if key not in _CACHE:
        _CACHE[key] = make_player(spec)
    return _CACHE[key]


def _referee_result(moves: list[tuple[str, Any]], size: int, komi: float, command: str) -> str:
    with GTPEngine(command, timeout=60) as ref:
        ref.setup(size, komi)
        for colour, move in moves:
            ref.play(colour, to_vertex(move))
        return ref.send("final_score")


def play_game(
    black: dict,
    white: dict,
    game_id: int = 0,
    size: int = 9,
    komi: float = 7.5,
    max_moves: int = 250,
    referee: str | None = REFEREE,
    sgf_dir: Path | None = None,
) -> GameResult:
    """Play one game between two player specs and return its :class:`GameResult`."""
    start = time.monotonic()
    players = {"b": _player(black), "w": _player(white)}
    res = GameResult(game_id, players["b"].name, players["w"].name)
    board = Board(size, komi=komi)
    try:
        for p in players.values():
            p.reset(size, komi)
        while not board.is_over and len(board.moves) < max_moves:
            colour = board.to_move
            move = players[colour].genmove(board)
            name = players[colour].name
            res.genmoves[name] = res.genmoves.get(name, 0) + 1
            if (getattr(players[colour], "last_stats", None) or {}).get("first_try_illegal"):
                res.first_try_illegal[name] = res.first_try_illegal.get(name, 0) + 1
            if move == "resign":
                res.winner, res.result = (
                    ("w" if colour == "b" else "b"),
                    f"{'W' if colour == 'b' else 'B'}+R",
                )
                break
            try:
                board.play(move)
            except IllegalMove as err:
                res.illegal_by, res.reason = colour, f"illegal move {to_vertex(move)}: {err}"
                res.winner, res.result = (
                    ("w" if colour == "b" else "b"),
                    f"{'W' if colour == 'b' else 'B'}+F",
                )
                break
            players["w" if colour == "b" else "b"].observe(colour, move)
        if not res.result:
            score = board.score()
            res.winner = None if score == 0 else ("b" if score > 0 else "w")
            res.result = board.result()
            if referee:
                res.referee = _referee_result(board.moves, size, komi, referee)
                ref_winner = res.referee[:1].lower() if res.referee[:1] in "BW" else None
                res.referee_agrees = ref_winner == res.winner
    except (GTPError, OSError, EOFError) as err:  # a crashed or hung engine voids the game
        res.void, res.winner, res.reason = True, None, f"{type(err).__name__}: {err}"
        for spec in (black, white):
            _CACHE.pop(json.dumps(spec, sort_keys=True), None)
    res.moves = [to_vertex(m) for _, m in board.moves]
    res.seconds = round(time.monotonic() - start, 2)
    if sgf_dir is not None and not res.void:
        sgf_dir.mkdir(parents=True, exist_ok=True)
        record = GameRecord(
            moves=list(board.moves),
            size=size,
            komi=komi,
            result=res.result,
            source=f"arena {res.black} vs {res.white}",
            game_id=game_id,
        )
        (sgf_dir / f"game_{game_id:05d}.sgf").write_bytes(to_sgf(record))
    return res


def _run(job: dict) -> GameResult:
    return play_game(**job)


def run_arena(jobs: Iterable[dict], workers: int = 2, progress: bool = True) -> list[GameResult]:
    """Play every job (kwargs of :func:`play_game`) across ``workers`` processes."""
    jobs = list(jobs)
    from tqdm import tqdm

    bar = tqdm(total=len(jobs), desc="arena", unit="game", disable=not progress)
    results: list[GameResult] = []
    if workers <= 1:
        for job in jobs:
            results.append(_run(job))
            bar.update()
    else:
        with mp.get_context("spawn").Pool(workers) as pool:
            for r in pool.imap_unordered(_run, jobs):
                results.append(r)
                bar.update()
    bar.close()
    return sorted(results, key=lambda r: r.game_id)


def schedule(
    agent: dict,
    opponents: list[dict],
    games_per_opponent: int,
    start_id: int = 0,
    **game_kwargs: Any,
) -> list[dict]:
    """Jobs for ``agent`` against each opponent, alternating colours game by game."""
    jobs = []
    gid = start_id
    for opp in opponents:
        for i in range(games_per_opponent):
            # a new seed per game: GNU Go and the random player are deterministic per seed
            rival = (
                dict(opp, seed=opp.get("seed", 0) + i)
                if opp.get("kind") in ("gtp", "random")
                else opp
            )
            black, white = (agent, rival) if i % 2 == 0 else (rival, agent)
            jobs.append(dict(black=black, white=white, game_id=gid, **game_kwargs))
            gid += 1
    return jobs


def summarise(results: list[GameResult]) -> dict:
    """Win/loss/void counts per pairing (``wins`` by our area score, ``referee_wins`` by GNU Go's
    ``final_score``, 0 where no referee ran) and referee agreement."""
    out: dict[str, Any] = {
        "games": len(results),
        "void": sum(r.void for r in results),
        "referee_disagreements": sum(r.referee_agrees is False for r in results),
        "forfeits": sum(r.illegal_by is not None for r in results),
        "resignations": {},  # per player: the games it resigned (GNU Go may, after a few moves)
        "pairs": {},
    }
    for r in results:
        if r.void:
            continue
        if r.result.endswith("+R"):
            loser = r.white if r.winner == "b" else r.black
            out["resignations"][loser] = out["resignations"].get(loser, 0) + 1
        ref_winner = r.referee[:1].lower() if r.referee[:1] in ("B", "W") else None
        for me, opp in ((r.black, r.white), (r.white, r.black)):
            rec = out["pairs"].setdefault(
                f"{me} vs {opp}", {"games": 0, "wins": 0.0, "referee_wins": 0}
            )
            rec["games"] += 1
            rec["wins"] += r.score_of(me)
            # GNU Go's final_score judges dead stones; our area score counts every stone alive
            rec["referee_wins"] += ref_winner == ("b" if me == r.black else "w")
    for rec in out["pairs"].values():
        rec["win_rate"] = rec["wins"] / rec["games"]
    moves: dict[str, list[int]] = {}
    for r in results:
        for name, n in r.genmoves.items():
            moves.setdefault(name, [0, 0])[0] += n
            moves[name][1] += r.first_try_illegal.get(name, 0)
    out["legal_first_try_pct"] = {
        n: 100 * (1 - bad / max(total, 1)) for n, (total, bad) in moves.items()
    }
    return out


def save_results(results: list[GameResult], path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps([asdict(r) for r in results], indent=1))


__all__ = [
    "GameResult",
    "play_game",
    "run_arena",
    "schedule",
    "summarise",
    "save_results",
    "from_vertex",
]
