"""Video-GoBench frame shards from SGF games (paper Sec. 3 and supplement C; ARCHITECTURE.md).

Each game is a video: the empty board, then one frame per ply, drawn by
:mod:`videoworld.go.render`. A sample is a clip of 1+H frames starting at the position after
``ply`` moves, tiled horizontally in ``frames.png`` (uint8 ``[S, (1+H)*S, 3]``), keyed
``g{game:06d}_p{ply:03d}``, with everything else in ``meta.json`` (the clip's moves, the moves
before it, who is to move, result, source, game id, ply, ``valid`` frames, the game's number of
random opening moves, and on the test split the oracle labels). Clips near the end of a game are padded by repeating the last frame (it looks
like the passes that end a game; ``valid`` counts the real frames); the final position, which has
no next move, is not a clip.

Splits are by game (:func:`videoworld.go.splits.split_games`: the test split is the
``--test-games`` smallest ids, val a seeded fraction of the rest). Positions with ``--colour`` to
move are kept (default black, the paper's training pairs); ``--colour-swap`` adds, on train and
val, the other colour's positions with the stone colours swapped so they read as Black to move.
``--symmetries N`` renders every train game in N of the 8 board symmetries
(:mod:`videoworld.go.augment`; the frames equal the pixel symmetry of the played game's, and
``meta.json`` holds the moved moves and ``symmetry``); val and test stay as played.
Train/val positions start at ``--min-train-move`` (default 0; set it to skip the random opening
moves of self-play games as targets), test positions at ``--min-test-move``; test positions carry the oracle labels shipped in
``data_recipes/go/test_labels.json`` (made by :mod:`data_recipes.go_label`).

Run: ``python -m data_recipes.go_shards`` (shipped games -> ``$VW_DATA/go/frames``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path

import cv2
import numpy as np
from einops import rearrange
from sgfmill import common

from data_recipes.go_label import DEFAULT_LABELS, clip_key
from videoworld.data.shards import ShardSetWriter, write_shard
from videoworld.go.augment import NUM_SYMMETRIES, swap_colours_grid, symmetry_grid, symmetry_point
from videoworld.go.board import other
from videoworld.go.render import get_renderer
from videoworld.go.sgf_io import GameRecord, load_games
from videoworld.go.splits import SPLITS, positions, wanted

RECIPE, RECIPE_VERSION = "go_shards", "1"
PNG_LEVEL = 6


def default_out() -> Path:
    return Path(os.environ.get("VW_DATA", "data")) / "go" / "frames"


def _vertex(move: tuple[int, int] | None) -> str:
    return "pass" if move is None else common.format_vertex(move)


def encode_png(image: np.ndarray, level: int = PNG_LEVEL) -> bytes:
    """Lossless PNG bytes of a uint8 RGB image at zlib ``level`` (decoded by ``decode_member``;
    about 10x smaller than OpenCV's default settings on board images)."""
    ok, buf = cv2.imencode(
        ".png", cv2.cvtColor(image, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, level]
    )
    if not ok:
        raise ValueError(f"PNG encoding failed for an image of shape {image.shape}")
    return buf.tobytes()


def _swap_result(result: str) -> str:
    r = result.strip()
    return {"B": "W", "W": "B"}[r[0].upper()] + r[1:] if r[:1].upper() in "BW" and r else r


def game_samples(rec: GameRecord, split: str, params: dict, labels: dict | None) -> Iterator[dict]:
    """All clips of one game for ``split`` (see the module docstring); on train, once per board
    symmetry ``k < params["symmetries"]`` (keys of ``k > 0`` end in ``_s{k}``)."""
    test = split == "test"
    grids = np.stack([b.grid for b in rec.boards()])  # [n+1, N, N]
    for k in range(params.get("symmetries", 1) if split == "train" else 1):
        moves = [(c, symmetry_point(m, k, rec.size)) for c, m in rec.moves]
        yield from _oriented_samples(rec, symmetry_grid(grids, k), moves, k, test, params, labels)


def _oriented_samples(
    rec: GameRecord,
    grids: np.ndarray,
    moves: list,
    k: int,
    test: bool,
    params: dict,
    labels: dict | None,
) -> Iterator[dict]:
    """The clips of one game whose boards are ``grids`` and moves ``moves`` (symmetry ``k``)."""
    H, colour = params["H"], params["colour"]
    renderer = get_renderer(params["image_size"], rec.size)
    n = len(moves)
    plies = positions(rec, colour, params["min_test_move"] if test else params["min_train_move"])
    jobs = [(p, False) for p in plies]
    if params["colour_swap"] and not test and colour != "both":
        start = params["min_train_move"]
        jobs += [(p, True) for p in range(start, n) if not wanted(moves[p][0], colour)]
        jobs.sort()
    frames = {False: renderer.render_many(grids)}
    if any(s for _, s in jobs):
        frames[True] = renderer.render_many(swap_colours_grid(grids))
    vertices = [_vertex(m) for _, m in moves]
    for p, swapped in jobs:
        idx = np.minimum(np.arange(p, p + H + 1), n)
        clip = rearrange(frames[swapped][idx], "t h w c -> h (t w) c")
        to_move = moves[p][0]
        key = clip_key(rec.game_id, p)
        meta = {
            "game_id": rec.game_id,
            "ply": p,
            "source": rec.source,
            "to_move": other(to_move) if swapped else to_move,
            "colour_swapped": swapped,
            "symmetry": k,
            "moves": vertices[p : p + H],
            "history": vertices[:p],
            "valid": int(min(H, n - p) + 1),
            "H": H,
            "result": _swap_result(rec.result) if swapped else rec.result,
            "komi": rec.komi,
            "num_moves": n,
            "board_size": rec.size,
            "random_opening": rec.random_opening,
        }
        if test and labels is not None:
            if key not in labels:
                raise KeyError(
                    f"test position {key} ({rec.source}) has no oracle label in "
                    f"{params['labels']}: run 'python -m data_recipes.go_label' with the same "
                    "--test-games / --min-move / --colour (or pass --labels none)"
                )
            meta["oracle"] = labels[key]
        yield {
            "__key__": f"{key}_s{k}" if k else key,
            "frames.png": encode_png(clip),
            "meta.json": meta,
        }


def _write_unit(job: tuple) -> tuple[str, int, int]:
    split_dir, index, split, records, params, labels = job
    samples = (s for rec in records for s in game_samples(rec, split, params, labels))
    return split, index, write_shard(split_dir, index, samples)


def build(
    games: Path | str = "data_recipes/go/games",
    out: Path | str | None = None,
    H: int = 5,
    image_size: int = 64,
    colour: str = "black",
    colour_swap: bool = False,
    test_games: int = 50,
    val_fraction: float = 0.05,
    seed: int = 0,
    min_test_move: int = 10,
    min_train_move: int = 0,
    games_per_shard: int = 20,
    labels: Path | str | None = DEFAULT_LABELS,
    workers: int | None = None,
    max_games: int | None = None,
    symmetries: int = 1,
) -> dict:
    """Write ``train`` / ``val`` / ``test`` shards of ``games`` under ``out``; returns a summary
    (per split: games, samples, shards written and skipped). ``symmetries`` > 1 renders each
    train game in that many of the 8 board symmetries (val and test stay as played)."""
    from multiprocessing import get_context

    from tqdm import tqdm

    from videoworld.go.splits import drop_cross_split_duplicates, split_games

    if H < 1:
        raise ValueError(f"H must be >= 1 (frames after the first), got {H}")
    if not 1 <= symmetries <= NUM_SYMMETRIES:
        raise ValueError(
            f"symmetries must be 1..{NUM_SYMMETRIES} (1: the games as played), got {symmetries}"
        )
    out = Path(out) if out is not None else default_out()
    records, report = load_games(games)
    if max_games is not None:
        records = records[:max_games]  # the smallest ids
    if not records:
        raise FileNotFoundError(f"no 9x9 games in {games} (import report: {report.as_dict()})")
    label_map = None
    if labels is not None and str(labels).lower() != "none":
        lp = Path(labels)
        if not lp.is_file():
            raise FileNotFoundError(
                f"oracle labels {lp} not found: run 'python -m "
                "data_recipes.go_label' first, or pass --labels none"
            )
        label_map = json.loads(lp.read_text())["labels"]
    by_id = {r.game_id: r for r in records}
    splits = split_games(by_id, test_games, val_fraction, seed)
    splits, dropped = drop_cross_split_duplicates(
        splits, {g: tuple(r.setup) + tuple(r.moves) for g, r in by_id.items()}
    )
    if label_map is not None:
        missing = [
            clip_key(g, q)
            for g in splits["test"]
            for q in positions(by_id[g], colour, min_test_move)
            if clip_key(g, q) not in label_map
        ]
        if missing:
            raise KeyError(
                f"{len(missing)} test positions (first {missing[0]}) have no oracle label in "
                f"{labels}: run 'python -m data_recipes.go_label --games {games}' with the same "
                "--test-games / --min-move / --colour, or pass --labels none"
            )
    params = dict(
        H=H,
        image_size=image_size,
        colour=colour,
        colour_swap=colour_swap,
        min_test_move=min_test_move,
        min_train_move=min_train_move,
        labels=str(labels),
        symmetries=symmetries,
    )
    writers = {s: ShardSetWriter(out / s, RECIPE, RECIPE_VERSION) for s in SPLITS}
    jobs = []
    for split in SPLITS:
        ids = splits[split]
        for index, lo in enumerate(range(0, len(ids), games_per_shard)):
            if not writers[split].done(index):
                unit = [by_id[i] for i in ids[lo : lo + games_per_shard]]
                jobs.append(
                    (
                        str(out / split),
                        index,
                        split,
                        unit,
                        params,
                        label_map if split == "test" else None,
                    )
                )
            else:
                writers[split].skipped += 1
    workers = max(1, min(workers or os.cpu_count() or 1, len(jobs) or 1))
    bar = tqdm(total=len(jobs), desc="go shards", unit="shard")
    if workers == 1:
        results = map(_write_unit, jobs)
        pool = None
    else:
        pool = get_context().Pool(workers)  # fork on Linux: workers inherit the imports
        results = pool.imap_unordered(_write_unit, jobs)
    try:
        for split, index, count in results:
            writers[split].record(index, count)
            bar.update()
    finally:
        bar.close()
        if pool is not None:
            pool.close()
            pool.join()
    S = image_size
    summary = {}
    for split in SPLITS:
        w = writers[split]
        manifest = w.finish(
            source=str(games),
            import_report=report.as_dict() if split == "train" else None,
            shapes={"frames.png": [S, (1 + H) * S, 3], "meta.json": []},
            dtypes={"frames.png": "uint8", "meta.json": "json"},
            H=H,
            image_size=S,
            board_size=9,
            colour=colour,
            colour_swap=colour_swap and split != "test",
            test_games=test_games,
            val_fraction=val_fraction,
            seed=seed,
            min_move=min_test_move if split == "test" else min_train_move,
            games_per_shard=games_per_shard,
            num_games=len(splits[split]),
            dropped_duplicate_games=dropped[split],
            max_games=max_games,
            **({"symmetries": symmetries} if symmetries > 1 and split == "train" else {}),
            game_ids=splits[split],
            oracle_labels=str(labels) if split == "test" and label_map is not None else None,
            padding="clips with fewer than H later frames repeat the last frame; meta.valid "
            "counts real frames",
        )
        summary[split] = {
            "games": len(splits[split]),
            "samples": manifest["num_samples"],
            "written": w.written,
            "skipped": w.skipped,
        }
    return summary


def main(argv: Sequence[str] | None = None) -> dict:
    """Command line for :func:`build` (``videoworld data go-shards``)."""
    p = argparse.ArgumentParser(prog="go-shards", description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--games", type=Path, default=Path("data_recipes/go/games"), help="SGF folder, .zip or .tar"
    )
    p.add_argument("--out", type=Path, default=None, help="default: $VW_DATA/go/frames")
    p.add_argument("--H", type=int, default=5, help="frames after the first in a clip")
    p.add_argument("--image-size", type=int, default=64, help="64 CPU default, 256 paper tier")
    p.add_argument("--colour", default="black", choices=["black", "white", "both"])
    p.add_argument(
        "--colour-swap",
        action="store_true",
        help="add the other colour's positions with colours swapped (train/val)",
    )
    p.add_argument("--test-games", type=int, default=50, help="test games (smallest ids)")
    p.add_argument("--val-fraction", type=float, default=0.05)
    p.add_argument("--seed", type=int, default=0, help="seed of the val split")
    p.add_argument("--min-test-move", type=int, default=10, help="first ply of test positions")
    p.add_argument("--min-train-move", type=int, default=0, help="first ply of train/val positions")
    p.add_argument("--games-per-shard", type=int, default=20)
    p.add_argument("--labels", default=str(DEFAULT_LABELS), help="oracle labels JSON or 'none'")
    p.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    p.add_argument("--max-games", type=int, default=None, help="use only the first N games by id")
    p.add_argument(
        "--symmetries",
        type=int,
        default=1,
        help="render each train game in this many of the 8 board symmetries (1: as played)",
    )
    args = p.parse_args(argv)
    summary = build(
        args.games,
        args.out,
        args.H,
        args.image_size,
        args.colour,
        args.colour_swap,
        args.test_games,
        args.val_fraction,
        args.seed,
        args.min_test_move,
        args.min_train_move,
        args.games_per_shard,
        args.labels,
        args.workers,
        args.max_games,
        args.symmetries,
    )
    print(json.dumps(summary), file=sys.stderr)
    return summary


if __name__ == "__main__":
    main()
