"""The Video-GoBench shard recipe (data_recipes.go_shards) and statistics (data_recipes.go_stats)
on a handful of games: real shards that read back under the frames contract of
docs/ARCHITECTURE.md, splits disjoint by game, oracle labels on the test split, resumability."""

from __future__ import annotations

import json
import random

import numpy as np
import pytest
import webdataset as wds
from einops import rearrange

from data_recipes import go_shards, go_stats
from data_recipes.go_label import clip_key
from videoworld.data.shards import decode_member, list_shards, read_manifest
from videoworld.go.board import Board
from videoworld.go.render import read_board
from videoworld.go.sgf_io import GameRecord, load_games, to_sgf
from videoworld.go.splits import positions, split_games

H = 3
SIZE = 64


def random_game(seed: int, max_moves: int = 40) -> GameRecord:
    rng = random.Random(seed)
    board = Board(9)
    while not board.is_over and len(board.moves) < max_moves:
        legal = board.legal_moves()
        board.play(rng.choice(legal) if legal and len(board.moves) < max_moves - 2 else None)
    return GameRecord(list(board.moves), result=rng.choice(["B+3.5", "W+0.5", "W+R"]))


@pytest.fixture(scope="module")
def games(tmp_path_factory):
    root = tmp_path_factory.mktemp("go")
    folder = root / "games"
    folder.mkdir()
    for i in range(8):
        (folder / f"game_{i:06d}.sgf").write_bytes(to_sgf(random_game(i, 24 + 2 * i)))
    records, _ = load_games(folder)
    test_ids = split_games([r.game_id for r in records], test_games=2)["test"]
    labels = {
        clip_key(r.game_id, p): {"to_move": "b", "ply": p, "best": "E5", "top_moves": [["E5", 1.0]]}
        for r in records
        if r.game_id in test_ids
        for p in positions(r, "black", 10)
    }
    (root / "labels.json").write_text(json.dumps({"labels": labels}))
    return root


def read_split(split_dir):
    samples = []
    for shard in list_shards(split_dir):
        for s in wds.WebDataset(str(shard), shardshuffle=False):
            samples.append(
                {k: decode_member(k, v) if k.endswith(("png", "json")) else v for k, v in s.items()}
            )
    return samples


def test_shards_follow_the_frames_contract(games, tmp_path):
    out = tmp_path / "frames"
    summary = go_shards.main(
        [
            "--games",
            str(games / "games"),
            "--out",
            str(out),
            "--H",
            str(H),
            "--test-games",
            "2",
            "--val-fraction",
            "0.2",
            "--games-per-shard",
            "2",
            "--labels",
            str(games / "labels.json"),
            "--workers",
            "1",
        ]
    )
    ids = {}
    for split in ("train", "val", "test"):
        man = read_manifest(out / split)
        assert man["complete"] and man["H"] == H and man["image_size"] == SIZE
        assert man["shapes"]["frames.png"] == [SIZE, (1 + H) * SIZE, 3]
        assert man["dtypes"]["frames.png"] == "uint8" and man["source"]
        samples = read_split(out / split)
        assert len(samples) == man["num_samples"] == summary[split]["samples"] > 0
        ids[split] = {s["meta.json"]["game_id"] for s in samples}
        assert ids[split] == set(man["game_ids"])
        for s in samples:
            meta, clip = s["meta.json"], s["frames.png"]
            assert s["__key__"] == f"g{meta['game_id']:06d}_p{meta['ply']:03d}"
            assert clip.shape == (SIZE, (1 + H) * SIZE, 3) and clip.dtype == np.uint8
            assert meta["to_move"] == "b" and 2 <= meta["valid"] <= 1 + H
            assert len(meta["moves"]) == meta["valid"] - 1 and len(meta["history"]) == meta["ply"]
            frames = rearrange(clip, "h (t w) c -> t h w c", w=SIZE)
            board = Board(9)
            for v in meta["history"] + meta["moves"][:1]:
                board.play(None if v == "pass" else _point(v))
            first, second = read_board(frames[0]), read_board(frames[1])
            assert np.array_equal(second.grid, board.grid)
            assert all(
                np.array_equal(frames[k], frames[meta["valid"] - 1])
                for k in range(meta["valid"], 1 + H)
            )  # padding repeats the last frame
            assert first.grid.sum() <= second.grid.sum() + 2 * 81
            if split == "test":
                assert meta["ply"] >= 10 and meta["oracle"]["best"] == "E5"
    assert not (ids["train"] & ids["val"]) and not (ids["train"] & ids["test"])
    assert not (ids["val"] & ids["test"]) and ids["test"] == {0, 1}
    again = go_shards.build(
        games / "games",
        out,
        H=H,
        test_games=2,
        val_fraction=0.2,
        games_per_shard=2,
        labels=games / "labels.json",
        workers=1,
    )
    assert all(v["written"] == 0 and v["skipped"] > 0 for v in again.values())


def test_colour_swap_and_both_colours(games, tmp_path):
    kw = dict(H=1, test_games=2, val_fraction=0.0, games_per_shard=4, labels=None, workers=2)
    go_shards.build(games / "games", tmp_path / "swap", colour_swap=True, **kw)
    go_shards.build(games / "games", tmp_path / "both", colour="both", **kw)
    swap, both = read_split(tmp_path / "swap" / "train"), read_split(tmp_path / "both" / "train")
    assert {s["meta.json"]["to_move"] for s in swap} == {"b"}
    assert any(s["meta.json"]["colour_swapped"] for s in swap) and len(swap) == len(both)
    assert {s["meta.json"]["to_move"] for s in both} == {"b", "w"}
    swapped = next(s for s in swap if s["meta.json"]["colour_swapped"])
    plain = next(s for s in both if s["__key__"] == swapped["__key__"])
    g1, g2 = (
        read_board(swapped["frames.png"][:, :SIZE]).grid,
        read_board(plain["frames.png"][:, :SIZE]).grid,
    )
    assert np.array_equal(g1 == 1, g2 == 2) and np.array_equal(g1 == 2, g2 == 1)


def test_symmetries_render_each_train_game_in_every_orientation(games, tmp_path):
    from sgfmill.common import move_from_vertex

    from videoworld.go.augment import symmetry_clip, symmetry_point

    def parse_vertex(v):
        return move_from_vertex(v, 9)

    kw = dict(H=2, test_games=2, val_fraction=0.2, games_per_shard=4, labels=None, workers=1)
    go_shards.build(games / "games", tmp_path / "plain", **kw)
    go_shards.build(games / "games", tmp_path / "sym", symmetries=8, **kw)
    plain = {s["__key__"]: s for s in read_split(tmp_path / "plain" / "train")}
    sym = {s["__key__"]: s for s in read_split(tmp_path / "sym" / "train")}
    assert (
        len(sym) == 8 * len(plain) and read_manifest(tmp_path / "sym" / "train")["symmetries"] == 8
    )
    for key, s in sym.items():
        base, _, k = key.partition("_s")
        k = int(k or 0)
        src = plain[base]
        assert s["meta.json"]["symmetry"] == k and s["meta.json"]["ply"] == src["meta.json"]["ply"]
        assert np.array_equal(s["frames.png"], symmetry_clip(src["frames.png"], k))
        moved = [symmetry_point(parse_vertex(v), k) for v in src["meta.json"]["moves"]]
        assert [parse_vertex(v) for v in s["meta.json"]["moves"]] == moved
    for split in ("val", "test"):  # held-out splits stay as played
        a, b = read_split(tmp_path / "plain" / split), read_split(tmp_path / "sym" / split)
        assert [x["__key__"] for x in a] == [x["__key__"] for x in b]
        assert "symmetries" not in read_manifest(tmp_path / "sym" / split)
    with pytest.raises(ValueError, match="symmetries must be 1..8"):
        go_shards.build(games / "games", tmp_path / "bad", symmetries=9, **kw)


def test_min_train_move_max_games_and_stats_of_a_dataset(games, tmp_path):
    frames = tmp_path / "frames"
    go_shards.build(
        games / "games",
        frames,
        H=1,
        test_games=2,
        val_fraction=0.0,
        min_train_move=4,
        labels=None,
        workers=1,
        max_games=6,
    )
    plies = [s["meta.json"]["ply"] for s in read_split(frames / "train")]
    assert plies and min(plies) == 4 and read_manifest(frames / "train")["min_move"] == 4
    assert read_manifest(frames / "train")["game_ids"] == [2, 3, 4, 5]
    stats = go_stats.main(["--data", str(frames), "--out", str(tmp_path / "stats")])
    assert stats["num_games"] == 6 and stats["split_games"] == {"train": 4, "val": 0, "test": 2}


def test_missing_labels_say_what_to_run(games, tmp_path):
    (tmp_path / "empty.json").write_text(json.dumps({"labels": {}}))
    with pytest.raises(KeyError, match="go_label"):
        go_shards.build(
            games / "games", tmp_path / "x", test_games=2, labels=tmp_path / "empty.json", workers=1
        )


def test_stats_json_and_plots(games, tmp_path):
    stats = go_stats.main(
        ["--games", str(games / "games"), "--out", str(tmp_path), "--test-games", "2"]
    )
    assert stats["num_games"] == 8 and stats["duplicate_games"] == 0
    assert stats["test_in_train"]["share"][0] == 1.0  # the empty board is in every game
    assert stats["unique_states_train"]["unique"][0] == 1
    for name in (
        "stats.json",
        "unique_states.png",
        "test_in_train.png",
        "game_length.png",
        "results.png",
    ):
        assert (tmp_path / name).stat().st_size > 0


def _point(vertex: str):
    from sgfmill import common

    return common.move_from_vertex(vertex, 9)


def test_games_repeating_a_test_game_are_dropped_from_train_and_val(tmp_path):
    folder = tmp_path / "games"
    folder.mkdir()
    seeds = [0, 1, 2, 0, 3, 1, 4, 4]  # game 3 repeats test game 0; game 5 repeats test game 1
    for i, seed in enumerate(seeds):
        (folder / f"game_{i:06d}.sgf").write_bytes(to_sgf(random_game(seed, 20)))
    go_shards.build(
        folder, tmp_path / "frames", H=H, test_games=2, val_fraction=0.0, labels="none", workers=1
    )
    train = read_manifest(tmp_path / "frames" / "train")
    assert train["game_ids"] == [2, 4, 6, 7]  # 6 and 7 are twins of each other: both kept
    assert train["dropped_duplicate_games"] == [3, 5]
    assert read_manifest(tmp_path / "frames" / "test")["dropped_duplicate_games"] == []
