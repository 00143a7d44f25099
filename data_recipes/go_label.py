"""Oracle labels of the Video-GoBench test split (paper Sec. 4.1: Best-Action and Action-Value).

For every test position (the test games of :func:`videoworld.go.splits.split_games`, positions
from ``--min-move`` on whose side to move matches ``--colour``) the oracle engine, GNU Go level 10
by default, gives its best move (``reg_genmove``, which does not play it) and its ranked candidates
with values (``top_moves_black`` / ``top_moves_white``). Labels are written to one JSON file,
keyed like the shards (``g{game:06d}_p{ply:03d}``), shipped in the repo
(``data_recipes/go/test_labels.json``) so evaluation never recomputes them. The run is
resumable: positions already in the file are skipped, and the file is saved every few positions.

Run: ``python -m data_recipes.go_label --games data_recipes/go/games``
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from sgfmill import common

from videoworld.go.gtp import DEFAULT_GNUGO, GTPEngine
from videoworld.go.sgf_io import GameRecord, load_games
from videoworld.go.splits import positions, split_games

DEFAULT_LABELS = Path("data_recipes/go/test_labels.json")


def clip_key(game_id: int, ply: int) -> str:
    """Shard key of the clip starting after ``ply`` moves of game ``game_id``."""
    return f"g{game_id:06d}_p{ply:03d}"


def _vertex(move: tuple[int, int] | None) -> str:
    return "pass" if move is None else common.format_vertex(move)


def parse_top_moves(reply: str) -> list[list]:
    """``"E5 38.14 C5 22.86"`` -> ``[["E5", 38.14], ["C5", 22.86]]``."""
    words = reply.split()
    return [[words[i].upper(), float(words[i + 1])] for i in range(0, len(words) - 1, 2)]


def label_position(engine: GTPEngine, record: GameRecord, ply: int) -> dict:
    """Set up the position after ``ply`` moves on ``engine`` and ask for its labels."""
    engine.setup(record.size, record.komi)
    for colour, point in record.setup:
        engine.play(colour, _vertex(point))
    for colour, move in record.moves[:ply]:
        engine.play(colour, _vertex(move))
    to_move = record.moves[ply][0]
    name = "black" if to_move == "b" else "white"
    best = engine.send(f"reg_genmove {name}").strip().upper()
    top = parse_top_moves(engine.send(f"top_moves_{name}"))
    return {"to_move": to_move, "ply": ply, "best": best, "top_moves": top}


def label(
    games: Path | str = "data_recipes/go/games",
    out: Path | str = DEFAULT_LABELS,
    test_games: int = 50,
    min_move: int = 10,
    colour: str = "black",
    stride: int = 1,
    engine: str = DEFAULT_GNUGO,
    level: int = 10,
    seed: int = 0,
    timeout: float = 120.0,
    save_every: int = 20,
    command: str = "",
) -> dict:
    """Label every test position of ``games`` into ``out`` (skipping labelled ones)."""
    from tqdm import tqdm

    records, _ = load_games(games)
    by_id = {r.game_id: r for r in records}
    test_ids = split_games(by_id, test_games=test_games)["test"]
    out = Path(out)
    data = json.loads(out.read_text()) if out.is_file() else {}
    labels: dict = data.get("labels", {})
    todo = [
        (gid, p)
        for gid in test_ids
        for p in positions(by_id[gid], colour, min_move, stride)
        if clip_key(gid, p) not in labels
    ]
    header = {
        "recipe": "go_label",
        "engine": engine.format(level=level, seed=seed),
        "level": level,
        "commands": ["reg_genmove <colour>", "top_moves_<colour>"],
        "test_games": test_games,
        "test_game_ids": test_ids,
        "min_move": min_move,
        "colour": colour,
        "stride": stride,
        "games": str(games),
        "command": command,
    }

    def save(complete: bool) -> None:
        body = {
            **header,
            "date": time.strftime("%Y-%m-%d %H:%M:%S"),
            "complete": complete,
            "num_labels": len(labels),
            "labels": dict(sorted(labels.items())),
        }
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_suffix(".json.partial")
        tmp.write_text(json.dumps(body, separators=(",", ":")))
        os.replace(tmp, out)

    if todo:
        with GTPEngine(engine, level=level, seed=seed, timeout=timeout) as eng:
            for i, (gid, p) in enumerate(tqdm(todo, desc="oracle labels", unit="pos")):
                labels[clip_key(gid, p)] = label_position(eng, by_id[gid], p)
                if (i + 1) % save_every == 0:
                    save(False)
    save(True)
    return {**header, "num_labels": len(labels)}


def main(argv: Sequence[str] | None = None) -> dict:
    """Command line for :func:`label` (``videoworld data go-label``)."""
    p = argparse.ArgumentParser(prog="go-label", description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--games", type=Path, default=Path("data_recipes/go/games"), help="SGF folder, .zip or .tar"
    )
    p.add_argument("--out", type=Path, default=DEFAULT_LABELS, help="labels JSON file")
    p.add_argument("--test-games", type=int, default=50, help="test games (smallest ids)")
    p.add_argument("--min-move", type=int, default=10, help="first ply of test positions")
    p.add_argument("--colour", default="black", choices=["black", "white", "both"])
    p.add_argument("--stride", type=int, default=1, help="keep every n-th test position")
    p.add_argument("--engine", default=DEFAULT_GNUGO, help="oracle GTP command line")
    p.add_argument("--level", type=int, default=10, help="oracle level ({level} in --engine)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--timeout", type=float, default=120.0, help="seconds per engine reply")
    args = p.parse_args(argv)
    cmd = " ".join(
        ["python -m data_recipes.go_label", *(argv if argv is not None else sys.argv[1:])]
    )
    return label(
        args.games,
        args.out,
        args.test_games,
        args.min_move,
        args.colour,
        args.stride,
        args.engine,
        args.level,
        args.seed,
        args.timeout,
        command=cmd,
    )


if __name__ == "__main__":
    main()
