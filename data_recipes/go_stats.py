"""Statistics of the Video-GoBench games (supplement C, fig. C.2).

From a frames dataset (``--data``: its manifests give the games and splits) or from a games
folder split like the shard recipe does (:func:`videoworld.go.splits.split_games`), writes ``stats.json`` and PNG plots (matplotlib, Agg backend) into ``--out``:

- ``unique_states.png`` (fig. C.2a): unique board states by move number in the training split,
  and their share of the games that reach that move;
- ``test_in_train.png`` (fig. C.2b): share of test-split board states at each move number that
  also occur (at any move number) in the training split; it should fall to ~0 in the middle game;
- ``game_length.png`` and ``results.png``: game-length and result distributions.

With ``--canonical`` board states equal up to the 8 symmetries count as one.
Duplicate games (identical move sequences) are counted in ``stats.json``.

Run: ``python -m data_recipes.go_stats --games data_recipes/go/games``
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections import Counter, defaultdict
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from videoworld.data.shards import read_manifest
from videoworld.go.augment import NUM_SYMMETRIES, symmetry_grid
from videoworld.go.sgf_io import GameRecord, load_games
from videoworld.go.splits import SPLITS, split_games


def default_out() -> Path:
    return Path(os.environ.get("VW_DATA", "data")) / "go" / "stats"


def state_key(grid: np.ndarray, canonical: bool = False) -> bytes:
    """Hashable board state; with ``canonical`` the smallest over the 8 symmetries."""
    if not canonical:
        return grid.tobytes()
    return min(symmetry_grid(grid, k).tobytes() for k in range(NUM_SYMMETRIES))


def states_by_move(records: list[GameRecord], canonical: bool = False) -> list[list[bytes]]:
    """For every game, its board-state keys after each ply (index = move number)."""
    return [[state_key(b.grid, canonical) for b in r.boards()] for r in records]


def _result_kind(result: str) -> str:
    r = result.strip().upper()
    if r[:2] in ("B+", "W+"):
        return r[0] + ("+R" if r[2:3] == "R" else "+score")
    return "draw/unknown" if r in ("0", "DRAW", "") else "other"


def compute(
    records: list[GameRecord], splits: dict[str, list[int]], canonical: bool = False
) -> dict:
    """All statistics as a JSON-able dict."""
    by_id = {r.game_id: r for r in records}
    records = [by_id[i] for ids in splits.values() for i in ids]  # the games of the splits
    train = [by_id[i] for i in splits["train"]]
    test = [by_id[i] for i in splits["test"]]
    train_states = states_by_move(train, canonical)
    unique: dict[int, set] = defaultdict(set)
    reach: Counter = Counter()
    for game in train_states:
        for m, key in enumerate(game):
            unique[m].add(key)
            reach[m] += 1
    all_train = set().union(*unique.values()) if unique else set()
    moves = sorted(unique)
    seen: Counter = Counter()
    total: Counter = Counter()
    for game in states_by_move(test, canonical):
        for m, key in enumerate(game):
            total[m] += 1
            seen[m] += key in all_train
    test_moves = sorted(total)
    lengths = [len(r.moves) for r in records]
    results = Counter(_result_kind(r.result) for r in records)
    margins = []
    for r in records:
        res = r.result.strip().upper()
        try:
            margins.append(float(res[2:]) * (1 if res[0] == "B" else -1))
        except (ValueError, IndexError):
            pass
    seqs = Counter(tuple(r.moves) for r in records)
    return {
        "num_games": len(records),
        "split_games": {k: len(v) for k, v in splits.items()},
        "canonical": canonical,
        "unique_states_train": {
            "move": moves,
            "unique": [len(unique[m]) for m in moves],
            "games": [reach[m] for m in moves],
        },
        "unique_states_train_total": len(all_train),
        "test_in_train": {
            "move": test_moves,
            "share": [seen[m] / total[m] for m in test_moves],
            "positions": [total[m] for m in test_moves],
        },
        "game_length": {
            "mean": float(np.mean(lengths)) if lengths else 0.0,
            "min": min(lengths, default=0),
            "max": max(lengths, default=0),
            "histogram": dict(sorted(Counter(lengths).items())),
        },
        "results": dict(results),
        "black_win_share": sum(1 for r in records if r.winner == "b") / max(1, len(records)),
        "margins_black_minus_white": margins,
        "duplicate_games": sum(c - 1 for c in seqs.values() if c > 1),
    }


def plot(stats: dict, out: Path) -> list[Path]:
    """Write the four PNG plots; returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []

    def save(fig, name: str) -> None:
        path = out / name
        fig.tight_layout()
        fig.savefig(path, dpi=100)
        plt.close(fig)
        paths.append(path)

    u = stats["unique_states_train"]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(u["move"], u["unique"], label="unique states")
    ax.plot(u["move"], u["games"], "--", label="games reaching the move")
    ax.set(xlabel="move number", ylabel="count", title="Unique board states (train), cf. C.2a")
    ax.legend()
    save(fig, "unique_states.png")

    t = stats["test_in_train"]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(t["move"], [100 * s for s in t["share"]])
    ax.set(
        xlabel="move number",
        ylabel="% of test states seen in train",
        ylim=(-2, 102),
        title="Test states also in train, cf. C.2b",
    )
    save(fig, "test_in_train.png")

    h = stats["game_length"]["histogram"]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.bar([int(k) for k in h], list(h.values()))
    ax.set(xlabel="game length (plies)", ylabel="games", title="Game lengths")
    save(fig, "game_length.png")

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 4))
    res = stats["results"]
    a1.bar(list(res), list(res.values()))
    a1.set(ylabel="games", title="Results")
    a2.hist(stats["margins_black_minus_white"], bins=30)
    a2.set(xlabel="Black - White (points)", title="Score margins")
    save(fig, "results.png")
    return paths


def run(
    games: Path | str | None = None,
    out: Path | str | None = None,
    test_games: int = 50,
    val_fraction: float = 0.05,
    seed: int = 0,
    canonical: bool = False,
    data: Path | str | None = None,
) -> dict:
    """Compute the statistics and write ``stats.json`` and the plots to ``out``.

    With ``data`` (a frames dataset folder made by :mod:`data_recipes.go_shards`), the splits and,
    unless ``games`` is given, the games are those recorded in its manifests; otherwise the games
    of ``games`` (default: the shipped ones) are split like the shard recipe does.
    """
    out = Path(out) if out is not None else default_out()
    out.mkdir(parents=True, exist_ok=True)
    splits = None
    if data is not None:
        manifests = {s: read_manifest(Path(data) / s, "make data") for s in SPLITS}
        splits = {s: list(m["game_ids"]) for s, m in manifests.items()}
        games = games or manifests["train"]["source"]
    games = games or "data_recipes/go/games"
    records, report = load_games(games)
    if not records:
        raise FileNotFoundError(
            f"no 9x9 games in {games}: run 'python -m data_recipes."
            "go_selfplay' or point --games at an SGF folder"
        )
    if splits is None:
        splits = split_games([r.game_id for r in records], test_games, val_fraction, seed)
    known = {r.game_id for r in records}
    missing = [g for ids in splits.values() for g in ids if g not in known]
    if missing:
        raise FileNotFoundError(
            f"{len(missing)} games of the dataset {data} (e.g. id {missing[0]}) are not in "
            f"{games}: pass the games folder the shards were made from with --games"
        )
    stats = {
        "source": str(games),
        "data": str(data) if data is not None else None,
        "import_report": report.as_dict(),
        **compute(records, splits, canonical),
    }
    (out / "stats.json").write_text(json.dumps(stats, indent=1))
    stats["plots"] = [str(p) for p in plot(stats, out)]
    return stats


def main(argv: Sequence[str] | None = None) -> dict:
    """Command line for :func:`run` (``videoworld data go-stats``)."""
    p = argparse.ArgumentParser(prog="go-stats", description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--games", type=Path, default=None, help="SGF folder, .zip or .tar (default: shipped)"
    )
    p.add_argument(
        "--data", type=Path, default=None, help="frames dataset: take its splits and games"
    )
    p.add_argument("--out", type=Path, default=None, help="default: $VW_DATA/go/stats")
    p.add_argument("--test-games", type=int, default=50)
    p.add_argument("--val-fraction", type=float, default=0.05)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--canonical", action="store_true", help="merge states equal up to symmetry")
    args = p.parse_args(argv)
    stats = run(
        args.games,
        args.out,
        args.test_games,
        args.val_fraction,
        args.seed,
        args.canonical,
        args.data,
    )
    print(
        f"{stats['num_games']} games, {stats['unique_states_train_total']} unique train "
        f"states, {stats['duplicate_games']} duplicate games; plots in {args.out or default_out()}",
        file=sys.stderr,
    )
    return stats


if __name__ == "__main__":
    main()
