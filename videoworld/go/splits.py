"""Game-level splits and clip positions of Video-GoBench (paper Sec. 3, supplement C).

No game is in two splits, and no game of one split repeats a game of another move for move
(:func:`drop_cross_split_duplicates`). The test split is a fixed, documented subset, the ``test_games`` games
with the smallest ids (so its oracle labels can be computed once and shipped); validation is a
seeded random ``val_fraction`` of the remaining games; the rest is training.

A clip starts at the position after ``ply`` moves and holds that frame and the next ``H``. Only
positions with at least one later move are used (the final position has no transition). Clips
near the end of a game that have fewer than ``H`` later frames are padded by repeating the last
frame, which looks exactly like the passes that end a game; ``valid`` (1..1+H) in the metadata
counts the real frames.
"""

from __future__ import annotations

import random
from collections.abc import Iterable

from videoworld.go.sgf_io import GameRecord

COLOURS = ("black", "white", "both")
SPLITS = ("train", "val", "test")


def split_games(
    game_ids: Iterable[int], test_games: int = 50, val_fraction: float = 0.05, seed: int = 0
) -> dict[str, list[int]]:
    """Assign games to ``train`` / ``val`` / ``test`` (test: the smallest ``test_games`` ids)."""
    ids = sorted(set(game_ids))
    if test_games < 0 or not 0.0 <= val_fraction < 1.0:
        raise ValueError(
            f"need test_games >= 0 and 0 <= val_fraction < 1, got {test_games}, {val_fraction}"
        )
    test = ids[:test_games]
    rest = ids[test_games:]
    rng = random.Random(seed)
    shuffled = list(rest)
    rng.shuffle(shuffled)
    n_val = round(len(rest) * val_fraction)
    val = sorted(shuffled[:n_val])
    train = sorted(shuffled[n_val:])
    return {"train": train, "val": val, "test": test}


def drop_cross_split_duplicates(
    splits: dict[str, list[int]], sequence: dict[int, object]
) -> tuple[dict[str, list[int]], dict[str, list[int]]]:
    """Remove from val, then train, every game whose ``sequence`` (e.g. its move list) equals a
    game already in an earlier split (test, then val): GNU Go self-play repeats whole games now
    and then, and such a twin would put a test game into training. Duplicates inside one split
    stay. Returns the kept splits and the dropped game ids per split."""
    seen: set = set()
    kept: dict[str, list[int]] = {}
    dropped: dict[str, list[int]] = {}
    for name in ("test", "val", "train"):
        ids = splits.get(name, [])
        kept[name] = [g for g in ids if sequence[g] not in seen]
        dropped[name] = [g for g in ids if sequence[g] in seen]
        seen.update(sequence[g] for g in kept[name])
    return kept, dropped


def wanted(to_move: str, colour: str) -> bool:
    """Whether a position with ``to_move`` (``"b"``/``"w"``) is kept for ``colour``."""
    if colour not in COLOURS:
        raise ValueError(f"colour must be one of {COLOURS}, got {colour!r}")
    return colour == "both" or to_move == colour[0]


def positions(
    record: GameRecord, colour: str = "black", min_move: int = 0, stride: int = 1
) -> list[int]:
    """Plies ``p`` (position after ``p`` moves) whose side to move matches ``colour``, from
    ``min_move`` on, every ``stride``-th of them; only positions followed by a move."""
    plies = [p for p in range(min_move, len(record.moves)) if wanted(record.moves[p][0], colour)]
    return plies[::stride]
