"""The shard layer: atomic, resumable writing; manifests; member encoding round trips."""

from __future__ import annotations

import json

import numpy as np
import pytest

from videoworld.data import ShardSetWriter, decode_member, encode_member, list_shards, read_manifest


def _samples(shard: int, n: int = 3):
    for j in range(n):
        yield {
            "__key__": f"g{shard:06d}_p{j:03d}",
            "frames.png": np.full((4, 8, 3), j, np.uint8),
            "tokens.npy": np.arange(6, dtype=np.uint16).reshape(2, 3),
            "meta.json": {"ply": j},
        }


@pytest.mark.parametrize(
    "name,value",
    [
        ("frames.png", np.random.default_rng(0).integers(0, 255, (5, 7, 3), dtype=np.uint8)),
        ("mask.png", np.random.default_rng(1).integers(0, 255, (5, 7), dtype=np.uint8)),
        ("codes.npy", np.array([3, -1, 7], np.int16)),
        ("meta.json", {"moves": ["C3", "pass"], "to_move": "B"}),
        ("note.txt", "hello"),
    ],
)
def test_member_round_trip(name, value):
    back = decode_member(name, encode_member(name, value))
    if isinstance(value, np.ndarray):
        assert back.dtype == value.dtype and np.array_equal(back, value)
    else:
        assert back == value


def test_png_refuses_non_uint8():
    with pytest.raises(TypeError, match="uint8"):
        encode_member("frames.png", np.zeros((2, 2, 3), np.float32))


def test_write_manifest_and_resume(tmp_path):
    split = tmp_path / "frames" / "train"
    writer = ShardSetWriter(split, recipe="test")
    for i in range(3):
        assert writer.write(i, _samples(i)) == 3
    manifest = writer.finish(source="unit test", shapes={"frames.png": [4, 8, 3]})
    assert manifest["num_shards"] == 3 and manifest["num_samples"] == 9 and manifest["complete"]
    assert read_manifest(split)["source"] == "unit test"
    assert [p.name for p in list_shards(split)] == [f"shard-{i:06d}.tar" for i in range(3)]

    # Re-running skips complete shards without consuming their sample generators.
    again = ShardSetWriter(split, recipe="test")

    def explode():
        raise AssertionError("a complete shard was rewritten")
        yield  # pragma: no cover

    assert again.write(1, explode()) == 3
    assert again.skipped == 1


def test_killed_write_leaves_no_half_shard(tmp_path):
    split = tmp_path / "train"
    writer = ShardSetWriter(split, recipe="test")

    def dies():
        yield from _samples(0, 2)
        raise KeyboardInterrupt("killed")

    with pytest.raises(KeyboardInterrupt):
        writer.write(0, dies())
    assert list(split.glob("*.tar*")) == []
    # A stale partial file from a hard kill is cleaned when the recipe restarts.
    (split / "shard-000004.tar.partial").write_bytes(b"half")
    ShardSetWriter(split, recipe="test")
    assert not (split / "shard-000004.tar.partial").exists()


def test_missing_manifest_names_make_target(tmp_path):
    with pytest.raises(FileNotFoundError, match="make data"):
        read_manifest(tmp_path / "nothing")


def test_manifest_is_valid_json_while_incomplete(tmp_path):
    writer = ShardSetWriter(tmp_path / "s", recipe="test")
    writer.write(0, _samples(0))
    manifest = json.loads((tmp_path / "s" / "manifest.json").read_text())
    assert manifest["complete"] is False and manifest["num_samples"] == 3


def test_first_members_reads_the_head_of_a_split_in_order(tmp_path):
    from videoworld.data.shards import first_members

    split = tmp_path / "frames" / "train"
    writer = ShardSetWriter(split, recipe="test")
    for i in range(3):
        writer.write(i, _samples(i))
    writer.finish(source="unit test")
    every = [s["meta.json"] for i in range(3) for s in _samples(i)]
    assert first_members(split, "meta.json", 4) == every[:4]  # crosses a shard boundary
    assert first_members(split, "meta.json", 100) == every  # a smaller split: all of it
    assert first_members(split, "meta.json") == every  # n=None: the whole split
    with pytest.raises(FileNotFoundError, match="make tokenizer"):
        first_members(tmp_path / "empty", "meta.json", 1, "make tokenizer")
