"""LDM through the real CLI: smoke fit -> evidence JSON, PCA figure and projector -> export of code
shards that mirror the frames shards -> load_from_checkpoint with the downstream API."""

from __future__ import annotations

import json
import shutil
import tarfile
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import TINY_H
from videoworld.cli import main
from videoworld.data.shards import decode_member, read_manifest

SMOKE = "configs/smoke/ldm.yaml"


def members(shard: Path) -> list[tuple[str, bytes]]:
    with tarfile.open(shard) as tf:
        return [(m.name, tf.extractfile(m).read()) for m in tf.getmembers() if m.isfile()]


@pytest.fixture
def own_frames(vw_env, frames_root, tmp_path, monkeypatch) -> Path:
    """A private copy of the toy frames (the export writes codes/ beside them)."""
    root = tmp_path / "data"
    shutil.copytree(frames_root / "go" / "frames", root / "go" / "frames")
    monkeypatch.setenv("VW_DATA", str(root))
    return root


def test_smoke_fit_evidence_export_mirror(vw_env, own_frames):
    frames_root = own_frames
    runs = Path(vw_env["VW_RUNS"]) / "go" / "ldm"
    main(["fit", "--config", SMOKE])
    ckpt = runs / "checkpoints" / "best.ckpt"
    assert ckpt.is_file() and (runs / "checkpoints" / "last.ckpt").is_file()
    evidence = json.loads((runs / "ldm_evidence.json").read_text())
    assert evidence["clips"] > 0 and evidence["copy_first_frame_mse"] > 0
    assert len(evidence["code_usage"]["distinct_per_step"]) == TINY_H
    assert (runs / evidence["figure"]).is_file()
    assert list(runs.rglob("projector_config.pbtxt")), "no TensorBoard embedding projector entry"

    for split in ("val", "test"):
        main(
            [
                "predict",
                "--config",
                SMOKE,
                "--ckpt_path",
                str(ckpt),
                "--data.init_args.predict_split",
                split,
            ]
        )
        src, out = frames_root / "go" / "frames" / split, frames_root / "go" / "codes" / split
        assert read_manifest(out)["shard_counts"] == read_manifest(src)["shard_counts"]
        for shard in sorted(src.glob("shard-*.tar")):
            keys = [n.split(".")[0] for n, _ in members(shard) if n.endswith(".frames.png")]
            got = members(out / shard.name)
            assert [n.split(".")[0] for n, _ in got] == keys
            for name, data in got:
                assert name.endswith(".codes.npy")
                codes = decode_member(name, data)
                assert codes.dtype == np.int16 and codes.shape == (TINY_H,) and codes.min() >= 0

    from videoworld.ldm.module import LDMModule

    module = LDMModule.load_from_checkpoint(ckpt, map_location="cpu").eval()
    assert module.H == TINY_H and module.num_codes == 1000


def test_config_H_must_match_the_shards(vw_env):
    with pytest.raises(ValueError, match="H=5 but the clips"):
        main(["fit", "--config", SMOKE, "--model.init_args.H", "5", "--trainer.max_steps", "1"])
