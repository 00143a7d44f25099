"""Tokenizer through the real CLI: smoke fit -> quality JSON -> export -> token shards that mirror
the frames shards and decode to exactly the direct reconstruction; every shipped YAML builds."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
import yaml
from conftest import repo_root

from videoworld.cli import main
from videoworld.data.shards import decode_member, list_shards, read_manifest
from videoworld.tokenizer.data import TokenizerData
from videoworld.tokenizer.module import TokenizerModule

CONFIGS = ["configs/smoke/tokenizer.yaml", "configs/tokenizer.yaml", "configs/paper/tokenizer.yaml"]
# the 32 px toy clips of conftest are not Go renders: no board reader, 32 px -> 4x4 tokens
TOY = ["--model.init_args.board_reader", "null", "--model.init_args.image_size", "32",
       "--model.init_args.grid", "4"]  # fmt: skip


pytestmark = pytest.mark.usefixtures("one_thread")  # tests/conftest.py


@pytest.mark.parametrize("path", CONFIGS)
def test_every_tokenizer_yaml_builds(path):
    cfg = yaml.safe_load((repo_root() / path).read_text())
    assert cfg["model"]["class_path"] == "videoworld.tokenizer.module.TokenizerModule"
    module = TokenizerModule(**cfg["model"]["init_args"])
    data_args = {k: v for k, v in cfg["data"]["init_args"].items() if k != "data_dir"}
    TokenizerData(**data_args)
    assert module.grid[0] * 2 ** len(module.cfg.channel_mult) == module.cfg.image_size
    assert module.codebook_size <= 65536  # tokens.npy is uint16


def tar_samples(path: Path) -> list[dict]:
    import tarfile

    out: dict[str, dict] = {}
    with tarfile.open(path) as tar:
        for member in tar.getmembers():
            key, _, ext = member.name.partition(".")
            out.setdefault(key, {"__key__": key})[ext] = tar.extractfile(member).read()
    return list(out.values())


def test_smoke_fit_export_mirror_and_decode(vw_env, frames_root):
    smoke = "configs/smoke/tokenizer.yaml"
    main(["fit", "--config", smoke, *TOY])
    run = Path(vw_env["VW_RUNS"]) / "go" / "tokenizer"
    ckpt = run / "checkpoints" / "best.ckpt"
    assert ckpt.is_file() and (run / "checkpoints" / "last.ckpt").is_file()
    quality = json.loads((run / "tokenizer_quality.json").read_text())
    assert quality["split"] == "val" and quality["grid"] == [4, 4] and quality["go"] is None
    assert 0 < quality["codebook_usage"] <= 1 and quality["psnr"] > 0

    main(["predict", "--config", smoke, *TOY, "--ckpt_path", str(ckpt),
          "--data.init_args.predict_split", "val"])  # fmt: skip
    frames_dir, tokens_dir = (
        frames_root / "go" / "frames" / "val",
        frames_root / "go" / "tokens" / "val",
    )
    src, dst = read_manifest(frames_dir), read_manifest(tokens_dir)
    assert dst["shard_counts"] == src["shard_counts"] and dst["complete"]
    assert dst["dtypes"] == {"tokens.npy": "uint16"} and dst["codebook_size"] == 240

    module = TokenizerModule.load_from_checkpoint(ckpt, map_location="cpu").eval()
    shards = [p.name for p in list_shards(frames_dir)]
    assert [p.name for p in list_shards(tokens_dir)] == shards
    for name in shards:
        frames_samples, token_samples = (
            tar_samples(frames_dir / name),
            tar_samples(tokens_dir / name),
        )
        assert [s["__key__"] for s in token_samples] == [s["__key__"] for s in frames_samples]
        for fs, ts in zip(frames_samples, token_samples):
            assert set(ts) == {"__key__", "tokens.npy"}
            tokens = decode_member("tokens.npy", ts["tokens.npy"])
            clip = torch.from_numpy(decode_member("frames.png", fs["frames.png"]))
            frames = clip.unflatten(1, (-1, clip.shape[0])).permute(1, 3, 0, 2)  # [T, 3, S, S]
            assert tokens.dtype.name == "uint16" and tokens.shape == (frames.shape[0], 4, 4)
            ids = torch.from_numpy(tokens.astype("int64"))
            assert torch.equal(ids, module.encode(frames))
            assert torch.equal(module.decode(ids), module.decode(module.encode(frames)))
