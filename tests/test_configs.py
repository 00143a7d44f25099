"""Every shipped YAML builds (LightningCLI, run=False), and the CLI reports bad keys clearly."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = sorted(p for p in (ROOT / "configs").rglob("*.yaml"))
# Paper-tier and GPU configs are built on the CPU here; the rest of their settings are kept.
CPU = [
    "--trainer.accelerator",
    "cpu",
    "--trainer.devices",
    "1",
    "--trainer.strategy",
    "auto",
    "--trainer.precision",
    "32-true",
]


def build(config: Path, *extra: str):
    import lightning as L
    from lightning.pytorch.cli import LightningCLI

    return LightningCLI(
        model_class=L.LightningModule,
        datamodule_class=L.LightningDataModule,
        subclass_mode_model=True,
        subclass_mode_data=True,
        args=["--config", str(config), *CPU, *extra],
        parser_kwargs={"parser_mode": "omegaconf"},
        run=False,
        auto_configure_optimizers=False,
    )


def test_there_are_configs():
    assert CONFIGS, "no YAML under configs/"


@pytest.mark.parametrize(
    "config", CONFIGS, ids=[str(p.relative_to(ROOT / "configs")) for p in CONFIGS]
)
def test_config_builds(config, vw_env):
    cli = build(config)
    assert cli.model is not None and cli.datamodule is not None
    runs = vw_env["VW_RUNS"]
    assert str(cli.trainer.logger.log_dir).startswith(runs), "run folder must follow VW_RUNS"


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "videoworld.cli", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )


@pytest.mark.parametrize("config", [c for c in CONFIGS if "smoke" in c.parts][:1])
def test_unknown_key_is_named(config):
    out = _cli("fit", "--config", str(config), "--model.init_args.no_such_key", "3")
    assert out.returncode != 0 and "no_such_key" in out.stderr


@pytest.mark.parametrize("config", [c for c in CONFIGS if "smoke" in c.parts][:1])
def test_wrong_type_is_named(config):
    out = _cli("fit", "--config", str(config), "--data.init_args.batch_size", "many")
    assert out.returncode != 0 and "batch_size" in out.stderr


def test_top_level_help_lists_commands():
    out = _cli("--help")
    assert out.returncode == 0 and "fit|validate|test|predict" in out.stdout


def test_unknown_command_fails_clearly():
    out = _cli("nonsense")
    assert out.returncode != 0 and "unknown command 'nonsense'" in out.stderr


ROBOT_AR = [c for c in CONFIGS if "robot" in c.parts and c.stem.startswith("ar")]


@pytest.mark.parametrize("config", ROBOT_AR, ids=[c.stem for c in ROBOT_AR])
def test_robot_windows_match_the_layout_history(config):
    """The data's window length must be the layout's K, or the first training step fails."""
    import yaml

    cfg = yaml.safe_load(config.read_text())
    layout = cfg["model"]["init_args"]["layout"]
    assert cfg["data"]["init_args"]["steps"] == layout["steps"], config


@pytest.mark.parametrize(
    ("tier", "want"),
    [("smoke", "--max-games 60"), ("default", None), ("paper", "--image-size 256 --symmetries 8")],
)
def test_go_data_recipe_arguments_of_each_tier(tier, want, tmp_path):
    # `make -n` prints the tier's go_shards command without running it (no frames under VW_DATA)
    out = subprocess.run(
        ["make", "-n", "data", f"TIER={tier}", f"VW_DATA={tmp_path}"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    (line,) = [x for x in out.splitlines() if "data_recipes.go_shards" in x]
    assert f"--out {tmp_path}/go/frames" in line
    assert (want in line) if want else ("--symmetries" not in line and "--image-size" not in line)


def _dry_all(tmp_path, *args: str, target: str = "all") -> subprocess.CompletedProcess:
    """`make -n TARGET ARGS` with data and runs under ``tmp_path``: the commands it would run. The
    outer make's flags are dropped (under `make test` they would add "Entering directory" lines)."""
    env = {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL")}
    env |= {"VW_DATA": str(tmp_path / "data"), "VW_RUNS": str(tmp_path / "runs")}
    return subprocess.run(
        ["make", "-n", target, *args],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
    )


@pytest.mark.parametrize("jobs", ["2", "1"])
def test_make_all_lanes_share_the_cores(jobs, tmp_path):
    """`make all` (JOBS=2) trains the LDM beside the tokenizer and the video-only AR, and then
    Go's AR beside its IDM, one torch thread each; the eval, and everything with JOBS=1, keep
    every core."""
    dry = _dry_all(tmp_path, "TIER=smoke", f"JOBS={jobs}")
    assert dry.returncode == 0, dry.stderr
    out = dry.stdout
    fits = {
        config: line
        for line in out.splitlines()
        if "videoworld fit --config" in line
        for config in [line.split("--config ")[1].split()[0]]
    }
    lane = {f"configs/smoke/{s}.yaml" for s in ("tokenizer", "ldm", "ar_video_only", "ar", "idm")}
    assert set(fits) == lane, out
    for line in fits.values():
        assert line.startswith("OMP_NUM_THREADS=1 ") == (jobs == "2"), line
    (test,) = [x for x in out.splitlines() if "videoworld test --config" in x]
    assert not test.startswith("OMP_NUM_THREADS"), test
    assert f"-j{jobs}" in out


@pytest.mark.parametrize("domain", ["go", "robot"])
def test_make_all_names_the_ars_before_the_idm(domain, tmp_path):
    """With -j, make starts the ready goals in the order they are named: the AR, the longer of
    Go's two last fits since its 2500 steps, comes before the IDM, so it takes the lane the LDM
    frees first; every domain keeps the stages' order, with the eval after its stages."""
    dry = _dry_all(tmp_path, f"DOMAIN={domain}", "JOBS=2")
    assert dry.returncode == 0, dry.stderr
    (sub_make,) = [x for x in dry.stdout.splitlines() if x.startswith("make --no-print-directory")]
    goals = sub_make.split()[4:]
    assert sorted(goals) == sorted(set(goals)), goals
    assert {"data", "tokenizer", "ldm", "ar", "ar_video_only", "idm", "eval"} <= set(goals), goals
    assert goals.index("ar") < goals.index("ar_video_only") < goals.index("idm"), goals
    assert goals[-1 if domain == "go" else -2] == "eval", goals
    fits = [x for x in dry.stdout.splitlines() if "videoworld fit --config" in x]
    # tokenizer, LDM, both ARs, IDM, and the robot's oracle
    assert len(fits) == (5 if domain == "go" else 6), dry.stdout
    for line in fits:  # in lanes every domain's fits take one thread, the robot's after the LDM too
        assert line.startswith("OMP_NUM_THREADS=1 "), line


@pytest.mark.parametrize("tier, waits", [("default", False), ("smoke", True)])
def test_go_idm_waits_for_the_ar_only_when_it_reads_the_ars_outputs(tier, waits, tmp_path):
    """The Go IDM needs the AR only where its config sets ``ar_ckpt`` (the smoke tier: generated
    inputs); the CPU default trains on true next frames, so `make idm` fits no AR and `make all`
    can train the two side by side."""
    dry = _dry_all(tmp_path, f"TIER={tier}", target="idm")
    assert dry.returncode == 0, dry.stderr
    cfg = "configs" if tier == "default" else f"configs/{tier}"
    fits = [x.split("--config ")[1].split()[0] for x in dry.stdout.splitlines() if " fit " in x]
    assert fits[-1] == f"{cfg}/idm.yaml", dry.stdout
    assert (f"{cfg}/ar.yaml" in fits) == waits, fits


@pytest.mark.parametrize(
    "args, cfg",
    [
        (["TIER=paper"], "configs/paper"),
        (["DOMAIN=robot"], "configs/robot"),
        (["DOMAIN=robot", "TIER=paper"], "configs/robot/paper"),
    ],
)
def test_paper_tier_and_robot_run_one_stage_at_a_time(args, cfg, tmp_path):
    """The paper tier's stages each want the whole node, and the robot's tokenizer, its longest
    stage, is slowest at one thread in a lane: both chains run their stages one by one."""
    dry = _dry_all(tmp_path, *args)
    assert dry.returncode == 0, dry.stderr
    out = dry.stdout
    (sub_make,) = [x for x in out.splitlines() if x.startswith("make --no-print-directory -j")]
    assert sub_make.startswith("make --no-print-directory -j1 "), out
    assert f"videoworld fit --config {cfg}/ldm.yaml" in out
    assert f"videoworld test --config {cfg}/eval.yaml" in out  # the chain ends in the eval
    assert "OMP_NUM_THREADS" not in out, out


@pytest.mark.parametrize("tier", ["smoke", "default", "paper"])
def test_robot_recipe_renders_what_the_tiers_stages_read(tier, tmp_path):
    """The robot recipe's frame size and clip length (`make -n data DOMAIN=robot TIER=...`) are
    the tier's tokenizer and LDM image_size and H, and every step starts a clip (the ARs'
    windows of K steps need consecutive ones)."""
    import yaml

    dry = _dry_all(tmp_path, "DOMAIN=robot", f"TIER={tier}", target="data")
    assert dry.returncode == 0, dry.stderr
    (line,) = [x for x in dry.stdout.splitlines() if "data_recipes.robot_demos" in x]
    words = line.split()

    def arg(flag: str, default: int) -> int:
        return int(words[words.index(flag) + 1]) if flag in words else default

    folder = ROOT / "configs" / "robot" / ("" if tier == "default" else tier)
    tok, ldm = (
        yaml.safe_load((folder / f"{s}.yaml").read_text())["model"]["init_args"]
        for s in ("tokenizer", "ldm")
    )
    assert arg("--image-size", 64) == tok["image_size"] == ldm["image_size"], line
    assert arg("--H", 9) == ldm["H"], line
    assert arg("--clip-every", 3) == 1, line
