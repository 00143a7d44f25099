"""GNU Go self-play games for Video-GoBench (paper Sec. 3 and supplement C: the Go game source).

The paper's games come from KataGo self-play; we use GNU Go over GTP (any GTP engine works by
changing ``--engine``). Each game ``i`` gets seed ``seed + i`` and level ``levels[i % len]``,
optionally starts with ``--random-opening`` uniformly random legal moves (drawn from the same
seed) for diversity, and ends on two passes, a resignation or ``--max-moves``. Games are written
one SGF per game (``game_000123.sgf``, compact, no line wrapping) into ``--out`` with a
``manifest.json`` (levels, seeds, komi, date, command). Re-running skips games already written.

Run: ``python -m data_recipes.go_selfplay --out data_recipes/go/games --games 1000 --levels 8``
"""

from __future__ import annotations

import argparse
import json
import os
import random
import sys
import time
from collections.abc import Iterable, Sequence
from pathlib import Path

from sgfmill import common, sgf

from videoworld.go.board import Board, IllegalMove
from videoworld.go.gtp import DEFAULT_GNUGO, GTPEngine, GTPError

OPPONENTS = ("self", "random")

GAME_NAME = "game_{:06d}.sgf"
SAVE_EVERY = 10  # games between manifest updates
_ENGINE: GTPEngine | None = None  # one engine per worker process


def game_path(out: Path, index: int) -> Path:
    return Path(out) / GAME_NAME.format(index)


def _vertex(move: tuple[int, int] | None, size: int) -> str:
    return "pass" if move is None else common.format_vertex(move)


def play_game(
    engine: GTPEngine,
    index: int,
    level: int,
    seed: int,
    size: int = 9,
    komi: float = 7.5,
    random_opening: int = 2,
    max_moves: int = 200,
    opponent: str = "self",
    opponent_colour: str = "w",
) -> sgf.Sgf_game:
    """Play one self-play game on ``engine`` and return it as an SGF game.

    The engine gets ``set_random_seed seed`` and ``level level`` first (GNU Go commands; other
    engines that refuse them keep their own settings). The opening moves are random legal moves
    chosen by :class:`random.Random` ``(seed)``; the rest are the engine's ``genmove`` for both
    colours, except ``opponent_colour``'s when ``opponent`` is ``"random"``. Every move is checked
    by our rules (:class:`videoworld.go.board.Board`).
    """
    if opponent not in OPPONENTS:
        raise ValueError(f"opponent {opponent!r} is not known: use one of {OPPONENTS}")
    if opponent_colour not in ("b", "w"):
        raise ValueError(f"opponent_colour {opponent_colour!r} is not known: use 'b' or 'w'")
    from videoworld.evaluate.players import RandomPlayer

    rng = random.Random(seed)
    weak = RandomPlayer(seed) if opponent == "random" else None
    for cmd in (f"set_random_seed {seed}", f"level {level}"):
        try:
            engine.send(cmd)
        except GTPError:
            pass
    engine.setup(size, komi)
    board = Board(size, komi=komi)
    resigned: str | None = None
    while not board.is_over and len(board.moves) < max_moves:
        colour = board.to_move
        if len(board.moves) < random_opening:
            move = rng.choice(board.legal_moves())
            engine.play(colour, _vertex(move, size))
        elif weak is not None and colour == opponent_colour:
            move = weak.genmove(board)
            engine.play(colour, _vertex(move, size))
        else:
            reply = engine.genmove(colour).strip().lower()
            if reply == "resign":
                resigned = colour
                break
            move = None if reply == "pass" else common.move_from_vertex(reply, size)
        try:
            board.play(move, colour)
        except IllegalMove as err:
            raise GTPError(
                f"game {index}: engine move {move} is illegal by our rules: {err}"
            ) from err
    if resigned:
        result = f"{'W' if resigned == 'b' else 'B'}+R"
    else:
        try:
            result = engine.send("final_score")
        except GTPError:
            result = board.result()
    game = sgf.Sgf_game(size=size)
    root = game.get_root()
    name = f"GNU Go level {level}"
    names = {"b": name, "w": name}
    if weak is not None:
        names[opponent_colour] = "random"
    for prop, value in (
        ("KM", komi),
        ("RU", "Chinese"),
        ("PB", names["b"]),
        ("PW", names["w"]),
        ("RE", result),
        ("GN", f"selfplay-{index:06d}"),
    ):
        root.set(prop, value)
    comment = f"seed={seed} level={level} random_opening={random_opening}"
    if weak is not None:
        comment += f" opponent=random opponent_colour={opponent_colour}"
    root.set("GC", comment)
    for colour, move in board.moves:
        game.extend_main_sequence().set_move(colour, move)
    return game


def _init_worker(engine_cmd: str, timeout: float) -> None:
    global _ENGINE
    _ENGINE = GTPEngine(engine_cmd, level=1, seed=0, timeout=timeout)


def _close_worker() -> None:
    global _ENGINE
    if _ENGINE is not None:
        _ENGINE.close()
        _ENGINE = None


def _worker_game(job: tuple[int, int, int, dict, str]) -> tuple[int, int]:
    index, level, seed, opts, out = job
    assert _ENGINE is not None
    game = play_game(_ENGINE, index, level, seed, **opts)
    path = game_path(Path(out), index)
    tmp = path.with_suffix(".sgf.partial")
    tmp.write_bytes(game.serialise(wrap=None))
    os.replace(tmp, path)
    return index, len(game.get_main_sequence()) - 1


def generate(
    out: Path | str = "data_recipes/go/games",
    games: int = 1000,
    levels: Sequence[int] = (8,),
    seed: int = 0,
    random_opening: int = 2,
    size: int = 9,
    komi: float = 7.5,
    max_moves: int = 200,
    workers: int | None = None,
    engine: str = DEFAULT_GNUGO,
    timeout: float = 120.0,
    start: int = 0,
    command: str = "",
    opponent: str = "self",
    opponent_colour: str = "w",
) -> dict:
    """Generate games ``start .. start+games-1`` into ``out`` (skipping finished ones) and write
    ``manifest.json``. Returns the manifest."""
    from multiprocessing import get_context

    from tqdm import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for stale in out.glob("*.partial"):
        stale.unlink()
    levels = list(levels)
    if opponent not in OPPONENTS:
        raise SystemExit(f"--opponent {opponent!r} is not known: use one of {', '.join(OPPONENTS)}")
    opts = dict(
        size=size,
        komi=komi,
        random_opening=random_opening,
        max_moves=max_moves,
        opponent=opponent,
        opponent_colour=opponent_colour,
    )
    jobs = [
        (i, levels[i % len(levels)], seed + i, opts, str(out))
        for i in range(start, start + games)
        if not game_path(out, i).is_file()
    ]
    manifest = {
        "recipe": "go_selfplay",
        "engine": engine,
        "levels": levels,
        "level_of_game": "levels[index % len(levels)]",
        "seed": seed,
        "seed_of_game": "seed + index",
        "random_opening": random_opening,
        "komi": komi,
        "size": size,
        "max_moves": max_moves,
        "opponent": opponent,
        "opponent_colour": opponent_colour if opponent != "self" else None,
        "games_requested": [start, start + games],
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        "command": command or " ".join(["python -m data_recipes.go_selfplay", *sys.argv[1:]]),
    }
    old = out / "manifest.json"
    if old.is_file():
        prev = json.loads(old.read_text())
        manifest["first_date"] = prev.get("first_date", prev.get("date"))
    workers = max(1, min(workers or os.cpu_count() or 1, len(jobs) or 1))
    engine_cmd = engine.replace("{level}", str(levels[0])).replace("{seed}", str(seed))

    def save() -> None:  # written at the start, every few games and at the end
        manifest["games_written"] = len(list(out.glob("game_*.sgf")))
        tmp = out / "manifest.json.partial"
        tmp.write_text(json.dumps(manifest, indent=1))
        os.replace(tmp, out / "manifest.json")

    save()
    pool = None
    results: Iterable = ()
    if jobs and workers == 1:  # in this process: no start-up cost
        _init_worker(engine_cmd, timeout)
        results = map(_worker_game, jobs)
    elif jobs:
        pool = get_context().Pool(workers, initializer=_init_worker, initargs=(engine_cmd, timeout))
        results = pool.imap_unordered(_worker_game, jobs)
    try:
        for i, _ in enumerate(tqdm(results, total=len(jobs), desc="self-play", unit="game")):
            if (i + 1) % SAVE_EVERY == 0:
                save()
    finally:
        if pool is not None:
            pool.terminate()  # workers are idle (or interrupted); their engines see EOF and exit
        _close_worker()
        save()
    return manifest


def main(argv: Sequence[str] | None = None) -> dict:
    """Command line for :func:`generate` (``videoworld data go-selfplay``)."""
    p = argparse.ArgumentParser(prog="go-selfplay", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=Path("data_recipes/go/games"), help="output folder")
    p.add_argument("--games", type=int, default=1000, help="number of games")
    p.add_argument("--start", type=int, default=0, help="index of the first game")
    p.add_argument("--levels", type=int, nargs="+", default=[8], help="engine levels, cycled")
    p.add_argument("--seed", type=int, default=0, help="game i uses seed + i")
    p.add_argument("--random-opening", type=int, default=2, help="random legal opening moves")
    p.add_argument("--size", type=int, default=9)
    p.add_argument("--komi", type=float, default=7.5)
    p.add_argument("--max-moves", type=int, default=200, help="stop a game after this many plies")
    p.add_argument(
        "--opponent", choices=OPPONENTS, default="self", help="'random': one colour plays randomly"
    )
    p.add_argument(
        "--opponent-colour", choices=("b", "w"), default="w", help="the random player's colour"
    )
    p.add_argument("--workers", type=int, default=None, help="engine processes (default: cores)")
    p.add_argument("--engine", default=DEFAULT_GNUGO, help="GTP engine command line")
    p.add_argument("--timeout", type=float, default=120.0, help="seconds per engine reply")
    args = p.parse_args(argv)
    cmd = " ".join(
        ["python -m data_recipes.go_selfplay", *(argv if argv is not None else sys.argv[1:])]
    )
    return generate(
        args.out,
        args.games,
        args.levels,
        args.seed,
        args.random_opening,
        args.size,
        args.komi,
        args.max_moves,
        args.workers,
        args.engine,
        args.timeout,
        args.start,
        cmd,
        args.opponent,
        args.opponent_colour,
    )


if __name__ == "__main__":
    main()
