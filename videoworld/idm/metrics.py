"""The IDM's validation metrics (supplement A): running sums reduced over DDP ranks, and the
``idm_metrics.json`` summary of Go's move accuracies or the robot's per-dimension errors."""

from __future__ import annotations

from typing import Any

import torch
from torchmetrics import Metric

GRIPPER = 6  # index of the gripper in the 7-D action
CONTINUOUS_NAMES = ("x", "y", "z", "roll", "pitch", "yaw")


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
