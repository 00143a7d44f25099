"""Scale: the same smoke config runs 2-process DDP on the CPU, and each training sample is seen
exactly once per epoch across the two ranks (and their workers)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest

from videoworld.data import read_manifest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
@pytest.mark.parametrize("workers", [0, 2])
def test_ddp_two_ranks_see_each_sample_once(frames_root, tmp_path, workers):
    seen_dir = tmp_path / "seen"
    probe = tmp_path / "probe.yaml"
    probe.write_text(
        "trainer:\n"
        "  callbacks:\n"
        "    - class_path: videoworld.data.probe.SeenKeys\n"
        f"      init_args: {{dirpath: {seen_dir}}}\n"
    )
    env = dict(os.environ, VW_DATA=str(frames_root), VW_RUNS=str(tmp_path / "runs"))
    cmd = [
        sys.executable,
        "-m",
        "videoworld.cli",
        "fit",
        "--config",
        "configs/smoke/ldm.yaml",
        "--config",
        str(probe),
        "--trainer.accelerator",
        "cpu",
        "--trainer.devices",
        "2",
        "--trainer.strategy",
        "ddp",
        "--trainer.max_steps",
        "-1",
        "--trainer.max_epochs",
        "2",
        "--trainer.limit_val_batches",
        "0",
        "--trainer.enable_checkpointing",
        "false",
        "--data.init_args.batch_size",
        "2",
        "--data.init_args.num_workers",
        str(workers),
    ]
    out = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    manifest = read_manifest(frames_root / "go" / "frames" / "train")
    for epoch in range(2):
        per_rank = [
            json.loads((seen_dir / f"seen_rank{r}_epoch{epoch}.json").read_text()) for r in range(2)
        ]
        assert all(per_rank), "a rank saw nothing"
        total = Counter(k for keys in per_rank for k in keys)
        assert sum(total.values()) == manifest["num_samples"]
        assert max(total.values()) == 1, "a sample was seen twice in one epoch"
        assert not set(per_rank[0]) & set(per_rank[1])
