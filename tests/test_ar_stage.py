"""AR stage end to end: every mode trains a few steps in smoke through the real CLI on tiny token
and code shards written here, the checkpoint serves ``generate_move``, and every shipped AR YAML
parses and builds."""

from __future__ import annotations

import json
from pathlib import Path

import lightning as L
import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from videoworld.ar.config import LayoutConfig
from videoworld.ar.data import ARData
from videoworld.ar.module import ARModule
from videoworld.cli import main
from videoworld.data import ShardSetWriter

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "configs" / "smoke" / "ar.yaml"
AR_CONFIGS = sorted(
    p.relative_to(ROOT)
    for p in (ROOT / "configs").rglob("ar*.yaml")
    if OmegaConf.load(p).model.class_path == "videoworld.ar.module.ARModule"
)


pytestmark = pytest.mark.usefixtures("one_thread")  # tests/conftest.py


def smoke_layout() -> LayoutConfig:
    return LayoutConfig(
        **{
            k: tuple(v) if isinstance(v, list) else v
            for k, v in OmegaConf.to_container(OmegaConf.load(SMOKE).model.init_args.layout).items()
        }
    )


def write_token_shards(
    root: Path, layout: LayoutConfig, splits: dict[str, int], per_shard: int = 6
) -> Path:
    """``go/tokens`` and ``go/codes`` shard sets as the tokenizer / LDM exports write them. The
    next board repeats the current one with one token changed, so there is something to learn."""
    rng = np.random.default_rng(0)
    h, w = layout.grid
    for split, shards in splits.items():
        tok_writer = ShardSetWriter(root / "go" / "tokens" / split, recipe="tests.ar")
        code_writer = ShardSetWriter(root / "go" / "codes" / split, recipe="tests.ar")
        for s in range(shards):
            toks, codes = [], []
            for p in range(per_shard):
                board = rng.integers(0, layout.frame_vocab, (h, w))
                clip = np.stack([board] * (1 + layout.H))
                clip[1:, p % h, p % w] = (board[p % h, p % w] + 1) % layout.frame_vocab
                toks.append(clip.astype(np.uint16))
                codes.append(rng.integers(0, layout.code_vocab, layout.H).astype(np.int16))
            keys = [f"g{s:06d}_p{2 * p:03d}" for p in range(per_shard)]
            tok_writer.write(s, [{"__key__": k, "tokens.npy": t} for k, t in zip(keys, toks)])
            code_writer.write(s, [{"__key__": k, "codes.npy": c} for k, c in zip(keys, codes)])
        tok_writer.finish(
            source="tests",
            shapes={"tokens.npy": [1 + layout.H, h, w]},
            dtypes={"tokens.npy": "uint16"},
        )
        code_writer.finish(
            source="tests", shapes={"codes.npy": [layout.H]}, dtypes={"codes.npy": "int16"}
        )
    return root


@pytest.fixture(scope="module")
def token_root(tmp_path_factory) -> Path:
    return write_token_shards(
        tmp_path_factory.mktemp("ar_data"), smoke_layout(), {"train": 2, "val": 1}
    )


@pytest.fixture(scope="module")
def tokenizer_ckpt(tmp_path_factory) -> Path:
    """An untrained smoke-size tokenizer saved as a checkpoint (decodes ids for the image strips)."""
    module = pytest.importorskip("videoworld.tokenizer.module")
    tok_args = OmegaConf.to_container(
        OmegaConf.load(ROOT / "configs/smoke/tokenizer.yaml").model.init_args
    )
    tok = module.TokenizerModule(**tok_args)
    path = tmp_path_factory.mktemp("tok") / "best.ckpt"
    torch.save(
        {
            "state_dict": tok.state_dict(),
            "hyper_parameters": dict(tok.hparams),
            "pytorch-lightning_version": L.__version__,
        },
        path,
    )
    return path


@pytest.fixture
def ar_env(tmp_path, token_root, monkeypatch) -> Path:
    monkeypatch.setenv("VW_DATA", str(token_root))
    monkeypatch.setenv("VW_RUNS", str(tmp_path / "runs"))
    return tmp_path / "runs"


def fit(config: str, *args: str) -> None:
    main(["fit", "--config", config, *args])


@pytest.mark.parametrize(
    ("config", "args", "run"),
    [
        ("configs/smoke/ar.yaml", ["--model.init_args.predict", "codes"], "ar"),
        ("configs/smoke/ar.yaml", ["--model.init_args.predict", "video"], "ar"),
        (
            "configs/smoke/ar_video_only.yaml",
            ["--model.init_args.tokenizer_ckpt", "null"],
            "ar_video_only",
        ),
    ],
    ids=["codes", "video", "ldm_none"],
)
def test_mode_trains_in_smoke(ar_env, config, args, run):
    if "--model.init_args.tokenizer_ckpt" not in args:
        args = [*args, "--model.init_args.tokenizer_ckpt", "null"]
    fit(config, *args)
    ckpts = ar_env / "go" / run / "checkpoints"
    assert (ckpts / "best.ckpt").is_file() and (ckpts / "last.ckpt").is_file()
    metrics = json.loads((ar_env / "go" / run / "metrics.json").read_text())
    assert np.isfinite(metrics["val/loss"]) and metrics["step"] == 4


def test_videoworld_trains_with_tokenizer_and_serves_moves(ar_env, tokenizer_ckpt, token_root):
    fit(
        str(SMOKE),
        "--model.init_args.tokenizer_ckpt",
        str(tokenizer_ckpt),
        "--trainer.max_steps",
        "6",
        "--trainer.val_check_interval",
        "6",
    )
    run = ar_env / "go" / "ar"
    metrics = json.loads((run / "metrics.json").read_text())
    for key in (
        "val/loss",
        "val/acc_frame",
        "val/acc_code",
        "val/gen_acc_code",
        "val/gen_acc_frame",
    ):
        assert np.isfinite(metrics[key]), key
    events = list(run.glob("events.out.tfevents.*"))
    assert events and max(e.stat().st_size for e in events) > 10_000  # image strips were written

    module = ARModule.load_from_checkpoint(run / "checkpoints" / "best.ckpt", map_location="cpu")
    layout = smoke_layout()
    boards = torch.randint(0, layout.frame_vocab, (3, *layout.grid))
    out = module.generate_move(
        boards, temperature=1.0, top_k=5, generator=torch.Generator().manual_seed(0)
    )
    assert out["codes"].shape == (3, layout.H) and out["next_tokens"].shape == (3, *layout.grid)
    size = OmegaConf.load(ROOT / "configs/smoke/tokenizer.yaml").model.init_args.image_size
    assert out["next_frame"].shape == (3, 3, size, size)
    assert 0 <= out["next_frame"].min() <= out["next_frame"].max() <= 1


def test_data_module_zips_tokens_and_codes(token_root):
    dm = ARData(data_dir=token_root / "go", batch_size=4, shuffle_buffer=1)
    batch = next(iter(dm.loader("val", train=False)))
    layout = smoke_layout()
    assert (
        batch["tokens"].shape == (4, 1 + layout.H, *layout.grid)
        and batch["tokens"].dtype == torch.int64
    )
    assert batch["codes"].shape == (4, layout.H)
    only = ARData(data_dir=token_root / "go", batch_size=4, ldm="none")
    assert "codes" not in next(iter(only.loader("val", train=False)))
    assert only.hparams.ldm == "none"


def test_code_weight_is_the_weighted_mean_of_the_kinds_losses(token_root):
    """``code_weight`` w: loss = (frame CE sum + w * code CE sum) / (frames + w * codes), with
    the logged per-kind losses unweighted; w = 1 is the plain mean, and w <= 0 is refused."""
    dm = ARData(data_dir=token_root / "go", batch_size=4, shuffle_buffer=1)
    batch = next(iter(dm.loader("val", train=False)))
    layout = smoke_layout()
    torch.manual_seed(0)
    plain = ARModule(model={"d_model": 32, "n_layers": 1, "n_heads": 2}, layout=layout)
    weighted = ARModule(
        model={"d_model": 32, "n_layers": 1, "n_heads": 2}, layout=layout, code_weight=8.0
    )
    weighted.load_state_dict(plain.state_dict())
    n_frame, n_code = (len(plain.target_pos[k]) for k in sorted(plain.target_pos))
    loss1, logs1 = plain.loss(batch)
    loss8, logs8 = weighted.loss(batch)
    frame, code = logs1["loss_frame"], logs1["loss_code"]
    assert n_code == layout.H and n_frame > n_code
    torch.testing.assert_close(loss1, (n_frame * frame + n_code * code) / (n_frame + n_code))
    torch.testing.assert_close(
        loss8, (n_frame * frame + 8 * n_code * code) / (n_frame + 8 * n_code)
    )
    torch.testing.assert_close(logs8["loss_code"], code)
    assert not torch.isclose(loss1, loss8)
    with pytest.raises(ValueError, match="code_weight must be > 0"):
        ARModule(layout=layout, code_weight=0.0)


@pytest.mark.parametrize("config", AR_CONFIGS, ids=[str(p) for p in AR_CONFIGS])
def test_every_ar_config_parses_and_builds(config, capsys, monkeypatch, tmp_path):
    monkeypatch.setenv("VW_RUNS", str(tmp_path))
    with pytest.raises(SystemExit) as exit_info:
        main(["fit", "--config", str(ROOT / config), "--print_config"])
    assert exit_info.value.code in (0, None)
    cfg = OmegaConf.create(capsys.readouterr().out)
    assert cfg.model.class_path == "videoworld.ar.module.ARModule"
    args = OmegaConf.to_container(cfg.model.init_args)
    args["tokenizer_ckpt"] = None
    with torch.device("meta"):  # paper sizes build without allocating memory
        module = ARModule(**args)
    assert module.layout.seq_len <= module.net.cfg.max_seq_len
    if "paper" in str(config) and "m.yaml" in str(config):
        expected = int(Path(config).stem.split("_")[-1][:-1]) * 1e6
        assert abs(module.net.num_params() - expected) / expected < 0.1
    data = OmegaConf.to_container(cfg.data.init_args)
    assert data["ldm"] == args["ldm"]


@pytest.mark.parametrize(
    "tier",
    [
        "configs",
        "configs/smoke",
        "configs/paper",
        "configs/robot",
        "configs/robot/smoke",
        "configs/robot/paper",
    ],
)
def test_ar_layout_matches_upstream_configs(tier):
    """The AR vocabularies, grid and H must be those the tier's tokenizer and LDM produce."""
    folder = ROOT / tier
    upstream = {s: folder / f"{s}.yaml" for s in ("tokenizer", "ldm")}
    if not all(p.is_file() for p in upstream.values()):
        pytest.skip(f"{tier} has no tokenizer.yaml / ldm.yaml yet")
    tok = OmegaConf.load(upstream["tokenizer"]).model.init_args
    ldm = OmegaConf.load(upstream["ldm"]).model.init_args
    names = ["ar.yaml", "ar_video_only.yaml", *(p.name for p in folder.glob("ar_*m.yaml"))]
    for name in names + (["ar_oracle.yaml"] if (folder / "ar_oracle.yaml").is_file() else []):
        layout = OmegaConf.load(folder / name).model.init_args.layout
        assert layout.frame_vocab == int(np.prod(tok.levels)), (name, "tokenizer levels")
        assert list(layout.grid) == [tok.grid, tok.grid], (name, "tokenizer grid")
        assert layout.code_vocab == int(np.prod(ldm.levels)), (name, "LDM levels")
        assert layout.H == ldm.H, (name, "LDM H")
