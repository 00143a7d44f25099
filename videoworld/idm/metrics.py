"""The IDM's robot loss and validation metrics (supplement A): running sums reduced over DDP
ranks, and the ``idm_metrics.json`` summary of Go's move accuracies or the robot's per-dimension
errors."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import torch
import torch.nn.functional as F
from torchmetrics import Metric

METRICS_FILE = "idm_metrics.json"
GRIPPER = 6  # index of the gripper in the 7-D action
CONTINUOUS_NAMES = ("x", "y", "z", "roll", "pitch", "yaw")


def chunked_labels(act: torch.Tensor, chunk: int) -> torch.Tensor:
    """Robot labels [B, 7] or [B, chunk, 7] -> [B, chunk, 7], checked against the IDM's ``chunk``."""
    act = act[:, None] if act.dim() == 2 else act
    if act.shape[1] != chunk:
        raise ValueError(
            f"the IDM regresses chunk={chunk} actions a sample but the data give "
            f"{act.shape[1]}: set data.init_args.chunk {chunk}"
        )
    return act


def robot_loss(out: torch.Tensor, act: torch.Tensor, gripper_loss: str = "bce") -> torch.Tensor:
    """Outputs and labels [B, chunk, 7]: MSE on xyz and Euler angles plus, with ``bce``, binary
    cross-entropy on the gripper logit (target: open, ``act[..., 6] > 0``); ``mse``: all MSE."""
    if gripper_loss == "mse":
        return F.mse_loss(out, act)
    cont = F.mse_loss(out[..., :GRIPPER], act[..., :GRIPPER])
    grip = F.binary_cross_entropy_with_logits(out[..., GRIPPER], (act[..., GRIPPER] > 0).float())
    return cont + grip


class Sums(Metric):
    """Running sums of a [D] vector and a sample count, reduced over DDP ranks."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.add_state("total", torch.zeros(dim, dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("n", torch.zeros((), dtype=torch.float64), dist_reduce_fx="sum")

    def update(self, values: torch.Tensor) -> None:  # values [B, D]
        self.total += values.detach().double().sum(0)
        self.n += values.shape[0]

    def compute(self) -> torch.Tensor:
        return self.total / self.n.clamp(min=1)


def go_summary(
    acc: Sums, reader_acc: Sums, gen_acc: Sums, reader_note: str | None
) -> tuple[dict[str, Any], dict[str, float]]:
    """(the ``val`` record, the TensorBoard scalars) of a Go validation epoch: the move accuracy
    on the true next frame, the pixel reader's, and on the AR's generated inputs when scored."""
    val: dict[str, Any] = {
        "move_accuracy_true_next_frame": acc.compute().item(),
        "reader_accuracy": reader_acc.compute().item() if reader_acc.n.item() else None,
    }
    logs = {"val/move_acc": val["move_accuracy_true_next_frame"]}
    if gen_acc.n.item():
        val["move_accuracy_generated"] = logs["val/move_acc_generated"] = gen_acc.compute().item()
    if reader_note is not None:
        val["reader_note"] = reader_note
    if val["reader_accuracy"] is not None:
        logs["val/reader_acc"] = val["reader_accuracy"]
    return val, logs


def robot_summary(
    sq_err: Sums, grip_acc: Sums, gen_err: Sums
) -> tuple[dict[str, Any], dict[str, float]]:
    """(the ``val`` record, the TensorBoard scalars) of a robot validation epoch: the squared
    error per action dimension, the gripper's accuracy, and the error on the AR's inputs."""
    mse = sq_err.compute()
    names = (*CONTINUOUS_NAMES, "gripper")
    val: dict[str, Any] = {
        "mse_per_dim": {n: v.item() for n, v in zip(names, mse)},
        "mse_continuous_mean": mse[:GRIPPER].mean().item(),
        "gripper_accuracy": grip_acc.compute().item(),
    }
    logs = {f"val/mse_{n}": v for n, v in val["mse_per_dim"].items()}
    logs["val/gripper_acc"] = val["gripper_accuracy"]
    if gen_err.n.item():
        val["mse_generated_continuous_mean"] = gen_err.compute().item()
        logs["val/mse_generated"] = val["mse_generated_continuous_mean"]
    return val, logs


def write_metrics(path: Path, module: Any, labelled: Any, val: dict[str, Any]) -> None:
    """``idm_metrics.json``: the module's domain, step and epoch, the ``labelled`` subset's
    summary, the ``val`` record and the first and latest train loss of the run."""
    losses = module._train_loss
    record = {
        "domain": module.hparams.domain,
        "global_step": int(module.global_step),
        "epoch": int(module.current_epoch),
        "labelled": labelled,
        "val": val,
        "train_loss_first": losses[0] if losses else None,
        "train_loss_last": losses[-1] if losses else None,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=1))
