"""bf16 precision on a CPU without native bf16 trains in fp32 (``videoworld.precision``)."""

from __future__ import annotations

import lightning as L
import pytest
import torch
from lightning.pytorch.demos.boring_classes import BoringDataModule, BoringModel

from videoworld.cli import _cli_class
from videoworld.precision import cpu_has_native_bf16, resolve_precision


@pytest.mark.parametrize("native", ["0", "1"])
def test_bf16_on_the_cpu_follows_the_cpus_support(native, monkeypatch, capsys):
    monkeypatch.setenv("VW_CPU_BF16", native)
    assert cpu_has_native_bf16() is (native == "1")
    got = resolve_precision("bf16-mixed", "cpu")
    if native == "1":
        assert got == "bf16-mixed" and capsys.readouterr().err == ""
    else:
        assert got == "32-true"
        err = capsys.readouterr().err
        assert "'bf16-mixed' -> '32-true'" in err and "VW_CPU_BF16=1" in err


def test_other_precisions_and_gpus_are_left_as_written(monkeypatch):
    monkeypatch.setenv("VW_CPU_BF16", "0")
    assert resolve_precision("32-true", "cpu") == "32-true"
    assert resolve_precision("16-mixed", "cpu") == "16-mixed"
    assert resolve_precision("bf16-mixed", "gpu") == "bf16-mixed"
    assert resolve_precision("bf16-mixed", "cuda") == "bf16-mixed"
    expected = "bf16-mixed" if torch.cuda.is_available() else "32-true"
    assert resolve_precision("bf16-mixed", "auto") == expected


@pytest.mark.parametrize(("native", "expected"), [("0", "32-true"), ("1", "bf16-mixed")])
def test_the_cli_builds_its_trainer_with_the_resolved_precision(
    native, expected, monkeypatch, tmp_path
):
    monkeypatch.setenv("VW_CPU_BF16", native)
    cli = _cli_class()(
        model_class=L.LightningModule,
        datamodule_class=L.LightningDataModule,
        subclass_mode_model=True,
        subclass_mode_data=True,
        run=False,
        args=[
            f"--model={BoringModel.__module__}.BoringModel",
            f"--data={BoringDataModule.__module__}.BoringDataModule",
            "--trainer.accelerator=cpu",
            "--trainer.precision=bf16-mixed",
            f"--trainer.default_root_dir={tmp_path}",
            "--trainer.logger=false",
        ],
        parser_kwargs={"parser_mode": "omegaconf"},
    )
    assert cli.trainer.precision == expected
    assert cli.config["trainer"]["precision"] == expected
