"""IDM data and training: the labelled subset, both domains' batches, the smoke config overfits.

The toy root holds Go clips (32 px, H = 2) whose label is the point really drawn in frame 1, and
mirrored ``codes`` shards; train, val and test hold different games (``game_id`` offsets), as the
real recipes do.
"""

from __future__ import annotations

import json
import random
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from videoworld.data import ShardSetWriter
from videoworld.idm.data import IDMData, group_of, labelled_groups, shard_keys

SIZE, H, CELL, BOARD = 32, 2, 3, 9
SPLITS = {"train": (0, 6), "val": (100, 2), "test": (200, 1)}  # first game id, games
PLIES = 4  # clips per game; one shard per game


pytestmark = pytest.mark.usefixtures("one_thread")  # tests/conftest.py


def _go_clip(rng: np.random.Generator) -> tuple[np.ndarray, int]:
    board = np.full((SIZE, SIZE, 3), (200, 160, 90), np.uint8)
    frames, labels = [], []
    for k in range(1 + H):
        if k:
            r, c = rng.integers(0, BOARD, size=2)
            board[2 + r * CELL : 2 + r * CELL + CELL, 2 + c * CELL : 2 + c * CELL + CELL] = (
                (20, 20, 20) if k % 2 else (235, 235, 235)
            )
            labels.append(int(r * BOARD + c))
        frames.append(board.copy())
    return np.concatenate(frames, axis=1), labels[0]


def write_toy_go(root: Path, seed: int = 0) -> Path:
    rng = np.random.default_rng(seed)
    for split, (first, games) in SPLITS.items():
        frames = ShardSetWriter(root / "go" / "frames" / split, recipe="tests.idm")
        codes = ShardSetWriter(root / "go" / "codes" / split, recipe="tests.idm codes")
        for s in range(games):
            game = first + s
            clips = [_go_clip(rng) for _ in range(PLIES)]
            keys = [f"g{game:06d}_p{p:03d}" for p in range(PLIES)]
            frames.write(
                s,
                [
                    {
                        "__key__": k,
                        "frames.png": f,
                        "meta.json": {"game_id": game, "ply": p, "move": m},
                    }
                    for p, (k, (f, m)) in enumerate(zip(keys, clips))
                ],
            )
            codes.write(
                s,
                [
                    {"__key__": k, "codes.npy": rng.integers(0, 1000, H).astype(np.int16)}
                    for k in keys
                ],
            )
        frames.finish(source="toy", H=H, image_size=SIZE)
        codes.finish(source="toy", H=H)
    return root


def write_toy_robot(root: Path) -> Path:
    rng = np.random.default_rng(1)
    for split in ("train", "val"):
        frames = ShardSetWriter(root / "robot" / "frames" / split, recipe="tests.idm")
        codes = ShardSetWriter(root / "robot" / "codes" / split, recipe="tests.idm codes")
        keys = [f"e{3 if split == 'val' else 1:06d}_t{t:04d}" for t in range(4)]
        acts = rng.uniform(-1, 1, (4, H, 7)).round(3)
        acts[..., 6] = np.sign(acts[..., 6])
        frames.write(
            0,
            [
                {
                    "__key__": k,
                    "frames.png": rng.integers(0, 256, (SIZE, (1 + H) * SIZE, 3), dtype=np.uint8),
                    "meta.json": {"actions": a.tolist(), "episode": 1},
                }
                for k, a in zip(keys, acts)
            ],
        )
        codes.write(
            0,
            [{"__key__": k, "codes.npy": rng.integers(0, 1000, H).astype(np.int16)} for k in keys],
        )
        frames.finish(source="toy", H=H, image_size=SIZE)
        codes.finish(source="toy", H=H)
    return root


@pytest.fixture(scope="module")
def idm_root(tmp_path_factory) -> Path:
    return write_toy_go(tmp_path_factory.mktemp("idm_data"))


def _groups(dm: IDMData, split: str) -> set[str]:
    return {
        group_of(k)
        for p in sorted(dm.split_dir("frames", split).glob("*.tar"))
        for k in shard_keys(p)
    }


def test_labelled_groups_depend_only_on_seed_and_groups():
    groups = [f"g{i:06d}" for i in range(200)]
    a = labelled_groups(groups, 0.1, seed=0)
    shuffled = groups[:]
    random.Random(5).shuffle(shuffled)
    assert len(a) == 20
    assert labelled_groups(shuffled, 0.1, seed=0) == a  # independent of order
    assert labelled_groups(groups, 0.1, seed=1) != a  # another seed, another subset
    assert a <= labelled_groups(groups, 0.5, seed=0)  # a larger fraction contains a smaller one
    assert labelled_groups(groups, count=7, seed=0) <= a
    assert len(labelled_groups(groups, 0.001, seed=0)) == 1  # at least one game


def test_data_module_keeps_labelled_games_and_full_val(idm_root):
    dm = IDMData(data_dir=idm_root / "go", batch_size=2, label_fraction=0.5, seed=3)
    sub = dm.labelled_subset()
    assert sub["summary"]["labelled_groups"] == 3 and sub["summary"]["total_groups"] == 6
    assert sub["summary"]["labelled_samples"] == 3 * PLIES == sum(sub["counts"])
    assert sub["groups"] <= _groups(dm, "train")
    assert not sub["groups"] & _groups(dm, "val")  # validation holds other games
    again = IDMData(data_dir=idm_root / "go", batch_size=2, label_fraction=0.5, seed=3)
    assert again.labelled_subset()["groups"] == sub["groups"]
    other = IDMData(data_dir=idm_root / "go", batch_size=2, label_fraction=0.5, seed=4)
    assert other.labelled_subset()["groups"] != sub["groups"]

    train_keys = [k for b in dm.train_dataloader() for k in b["__key__"]]
    assert len(train_keys) == 3 * PLIES
    assert {group_of(k) for k in train_keys} == sub["groups"]
    val = list(dm.val_dataloader())
    assert sum(len(b["__key__"]) for b in val) == 2 * PLIES
    batch = val[0]
    assert batch["frames"].shape == (2, 2, 3, SIZE, SIZE) and batch["frames"].dtype == torch.uint8
    assert batch["codes"].shape == (2, H) and batch["move"].shape == (2,)


def test_robot_batches(tmp_path):
    root = write_toy_robot(tmp_path)
    dm = IDMData(data_dir=root / "robot", domain="robot", batch_size=2)
    batch = next(iter(dm.train_dataloader()))
    assert batch["action"].shape == (2, 7) and batch["codes"].shape == (2, H)
    from videoworld.idm.module import IDMModule

    idm = IDMModule(domain="robot", hidden=32)
    loss = idm.training_step(batch, 0)
    assert loss.ndim == 0 and torch.isfinite(loss)


def test_smoke_config_overfits_one_batch(idm_root, tmp_path, monkeypatch):
    """configs/smoke/idm.yaml: one labelled game (4 clips = one batch), 30 steps; the train loss
    must fall at least 10x, and the run records how many labelled samples it used."""
    from videoworld.cli import main
    from videoworld.idm.module import load_idm

    runs = tmp_path / "runs"
    monkeypatch.setenv("VW_DATA", str(idm_root))
    monkeypatch.setenv("VW_RUNS", str(runs))
    main(
        [
            "fit",
            "--config",
            "configs/smoke/idm.yaml",
            "--model.init_args.ldm_ckpt",
            "null",
            "--model.init_args.ar_ckpt",
            "null",
        ]
    )
    record = json.loads((runs / "go" / "idm" / "idm_metrics.json").read_text())
    assert record["labelled"]["labelled_samples"] == PLIES
    assert record["labelled"]["labelled_groups"] == 1
    assert record["train_loss_first"] / record["train_loss_last"] >= 10.0
    assert record["val"]["samples"] == 2 * PLIES
    hparams = yaml.safe_load((runs / "go" / "idm" / "hparams.yaml").read_text())
    assert hparams["data/labelled_samples"] == PLIES
    idm = load_idm(runs / "go" / "idm" / "checkpoints" / "best.ckpt")
    frames = torch.zeros(1, 3, SIZE, SIZE, dtype=torch.uint8)
    assert idm.predict_move(frames, torch.zeros(1, H, dtype=torch.long), frames).shape == (1, 82)


@pytest.mark.parametrize("tier", ["smoke/idm.yaml", "idm.yaml", "paper/idm.yaml", "robot/idm.yaml"])
def test_every_idm_config_builds(tier, idm_root):
    from videoworld.idm.module import IDMModule

    cfg = yaml.safe_load(Path("configs", tier).read_text())
    model_args = {**cfg["model"]["init_args"], "ldm_ckpt": None}  # ar_ckpt: read in setup only
    assert cfg["model"]["class_path"] == "videoworld.idm.module.IDMModule"
    IDMModule(**model_args)
    data_args = {**cfg["data"]["init_args"], "data_dir": idm_root / "go"}
    assert cfg["data"]["class_path"] == "videoworld.idm.data.IDMData"
    IDMData(**data_args)


def test_label_curve_writes_png(idm_root, tmp_path, monkeypatch):
    from videoworld.idm.label_curve import main

    monkeypatch.setenv("VW_DATA", str(idm_root))
    out = tmp_path / "curve"
    assert (
        main(
            [
                "--config",
                "configs/smoke/idm.yaml",
                "--fractions",
                "0.2",
                "1.0",
                "--out",
                str(out),
                "--model.init_args.ldm_ckpt",
                "null",
                "--model.init_args.ar_ckpt",
                "null",
                "--trainer.max_steps",
                "2",
                "--trainer.val_check_interval",
                "2",
            ]
        )
        == 0
    )
    curve = json.loads((out / "label_curve.json").read_text())
    assert [p["labelled_samples"] for p in curve["points"]] == [2 * PLIES, 6 * PLIES]
    assert (out / "label_curve.png").stat().st_size > 0


def test_label_curve_keeps_the_callers_upstream_checkpoints(tmp_path, monkeypatch):
    """Each fraction's fit runs under its own VW_RUNS, so the LDM and AR checkpoints are resolved
    beforehand with the caller's; an explicit override wins."""
    from videoworld.idm.label_curve import _upstream_ckpts

    monkeypatch.setenv("VW_RUNS", str(tmp_path))
    got = _upstream_ckpts("configs/smoke/idm.yaml", [])  # it names the AR and its tokenizer
    assert got == [
        "--model.init_args.ldm_ckpt",
        str(tmp_path / "go/ldm/checkpoints/best.ckpt"),
        "--model.init_args.ar_ckpt",
        str(tmp_path / "go/ar/checkpoints/best.ckpt"),
        "--model.init_args.tokenizer_ckpt",
        str(tmp_path / "go/tokenizer/checkpoints/best.ckpt"),
    ]
    kept = _upstream_ckpts("configs/smoke/idm.yaml", ["--model.init_args.ar_ckpt", "null"])
    assert kept == got[:2] + got[4:]
    assert _upstream_ckpts("configs/idm.yaml", []) == got[:2]  # true next frames only
