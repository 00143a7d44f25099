"""LightningModule of the IDM (supplement A): losses, AdamW, metrics JSON, public predict API.

Losses: cross-entropy over ``board_size**2 + 1`` moves for Go; for the robot, MSE on the six
continuous values (xyz and Euler angles, CALVIN's scaled relative convention) and, by default,
binary cross-entropy on the gripper logit (``gripper_loss: bce``; the target is ``action[6] > 0``).
The gripper is a binary open/close signal, so a classification loss gives a calibrated
probability and an accuracy directly, where MSE regresses towards the mean near every switch;
``gripper_loss: mse`` is the paper's all-MSE variant.

The codes come in as LDM code ids and are turned into FSQ code vectors through a lookup table of
the whole implicit codebook (``[prod(levels), len(levels)]``, a persistent buffer), built from the
LDM's own ``ids_to_codes`` when fitting with ``ldm_ckpt`` (in ``setup``), else from ``fsq_levels``;
the checkpoint of the IDM therefore needs no LDM at inference.

With ``ar_ckpt`` the frozen AR model's generated next frame and codes replace the true ones in
``generated_fraction`` of every training batch, so that closed-loop inputs are in distribution
(issue 7's fine-tuning option; for the robot, issue 10), and validation also scores the IDM on
them: Go ``move_accuracy_generated``, robot ``mse_generated_continuous_mean``
(:mod:`videoworld.idm.generated`); Go's ``generated_target`` says which generated rows count.

With ``proprio`` (robot) the IDM also reads the robot's own state at x_t (CALVIN's ``robot_obs``
through :func:`videoworld.envs.proprio.proprio_features`, one more row beside the frame and code
rows), as CALVIN's policies do: the arm's pose in a 64-px frame is coarse. The data recipe
records it with every frame; the AR and LDM never read it.

With ``chunk`` > 1 (robot) the IDM regresses the clip's first ``chunk`` actions instead of one,
as the oracle does (ACT's action chunking, Zhao et al. 2023): the H codes summarise the coming H
frames, so they name more than the next step's motion. The agent executes the temporal ensemble
of the last ``chunk`` predictions for the step (``ensemble_decay``, the oracle's weights). Not in
the paper, whose IDM maps the codes to one action.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import lightning as L
import torch
import torch.nn.functional as F
from einops import rearrange

from videoworld.envs.proprio import PROPRIO_DIM, proprio_features
from videoworld.idm import metrics
from videoworld.idm.checkpoints import init_state, ldm_code_table
from videoworld.idm.generated import (
    GeneratedInputs,
    RobotGeneratedInputs,
    check_input_options,
    consistent_rows,
    generated_inputs,
    select_rows,
    still_rows,
    swapped_code_rows,
)
from videoworld.idm.metrics import CONTINUOUS_NAMES, GRIPPER, Sums, go_summary, robot_summary
from videoworld.idm.model import InverseDynamicsModel, fsq_code_table


class IDMModule(L.LightningModule):
    """Inverse Dynamics Model (supplement A): next frame (+ current frame) and H LDM codes -> action.

    Go: ``predict_move`` gives logits over ``board_size**2 + 1`` moves. Robot: ``predict_action``
    gives the 7-D relative action (gripper as +-1). Trained on a small labelled subset
    (:class:`videoworld.idm.data.IDMData`); validation writes ``idm_metrics.json`` in the run folder.
    ``ar_ckpt`` / ``generated_fraction``: the share of each training batch whose next frame and
    codes come from that frozen AR model (see the module docstring; 0 = scored only);
    ``tokenizer_ckpt``: the AR's tokenizer (Go: reads the boards and draws the next frames; the
    robot AR keeps none); ``None``: the path the AR checkpoint keeps.
    ``generated_target`` (Go): ``label`` trains every generated row towards the clip's move,
    ``consistent`` only those whose frame shows it
    (:func:`videoworld.idm.generated.consistent_rows`).
    ``init_ckpt``: an IDM checkpoint whose weights this fit starts from (e.g. a pre-training on
    true next frames, fine-tuned here with the AR's generated inputs); the optimiser starts afresh.
    ``still_fraction`` (Go): the share of each training batch shown with x_{t+1} := x_t and
    labelled a pass, codes kept (:func:`videoworld.idm.generated.still_rows`; 0 = off).
    ``swap_codes_fraction`` (Go): the share shown with another clip's codes, the frame's move
    the label (:func:`videoworld.idm.generated.swapped_code_rows`; 0 = off).
    ``chunk`` (robot): actions regressed per sample, ``ensemble_decay`` their closed-loop
    weights (see the module docstring; 1 = one action, the paper's IDM).
    """

    def __init__(
        self,
        domain: Literal["go", "robot"] = "go",
        ldm_ckpt: Path | None = None,
        fsq_levels: list[int] = [8, 8, 8, 5, 5, 5],  # noqa: B006 (jsonargparse default)
        board_size: int = 9,
        stack_current: bool = True,
        input_size: int | None = None,
        width: int = 512,
        hidden: int = 512,
        lr: float = 1e-4,
        weight_decay: float = 0.01,
        gripper_loss: Literal["bce", "mse"] = "bce",
        reader_baseline: bool = True,
        coord_channels: bool = False,
        ar_ckpt: Path | None = None,
        generated_fraction: float = 0.5,
        proprio: bool = False,
        tokenizer_ckpt: Path | None = None,
        init_ckpt: Path | None = None,
        generated_target: Literal["label", "consistent"] = "label",
        still_fraction: float = 0.0,
        swap_codes_fraction: float = 0.0,
        chunk: int = 1,
        ensemble_decay: float = 0.01,
    ) -> None:
        super().__init__()
        check_input_options(
            domain,
            proprio,
            generated_target,
            generated_fraction,
            still_fraction,
            swap_codes_fraction,
        )
        if chunk < 1 or (chunk > 1 and domain != "robot"):
            raise ValueError(f"chunk={chunk}: use 1, or chunk > 1 for the robot IDM only")
        self.save_hyperparameters()
        # a str, not a Path, so that checkpoints load with torch.load(weights_only=True)
        for name in ("ldm_ckpt", "ar_ckpt", "tokenizer_ckpt", "init_ckpt"):
            self.hparams[name] = None if self.hparams[name] is None else str(self.hparams[name])
        self._generated: GeneratedInputs | RobotGeneratedInputs | None = None
        self.out_dim = board_size * board_size + 1 if domain == "go" else (GRIPPER + 1) * chunk
        table = fsq_code_table(fsq_levels)  # replaced by the LDM's own table in setup("fit")
        self.register_buffer("code_table", table)
        self.model = InverseDynamicsModel(
            in_channels=6 if stack_current else 3,
            code_dim=table.shape[1],
            out_dim=self.out_dim,
            width=width,
            hidden=hidden,
            coord_channels=coord_channels,
            state_dim=PROPRIO_DIM if proprio else 0,
        )
        if domain == "go":
            self.acc, self.reader_acc, self.gen_acc = Sums(1), Sums(1), Sums(1)
        else:
            self.sq_err, self.grip_acc, self.gen_err = Sums(GRIPPER + 1), Sums(1), Sums(1)
        self.val_loss = Sums(1)
        self._reader_note: str | None = None
        self._train_loss: list[float] = []  # first and latest train loss of this run

    def setup(self, stage: str) -> None:
        """Before fitting, take the code table (and FSQ levels) from the LDM checkpoint, so the
        IDM reads codes exactly as the LDM wrote them. Building the module needs no LDM (configs
        build anywhere); fitting does."""
        if stage == "fit" and self.hparams.ar_ckpt is not None and self._generated is None:
            dm = getattr(self._trainer, "datamodule", None)
            self._generated = generated_inputs(self.hparams, getattr(dm, "data_dir", None))
        if stage != "fit":
            return
        path = self.hparams.ldm_ckpt
        if path is not None:
            self._take_ldm_table(Path(path))
        if self.hparams.init_ckpt is not None:
            # start from the weights of an IDM fit before
            init = init_state(Path(self.hparams.init_ckpt), self.code_table, self.hparams.ldm_ckpt)
            self.load_state_dict(init)

    def _take_ldm_table(self, path: Path) -> None:
        """The LDM checkpoint's code table (and FSQ levels) in place of ``fsq_levels``'s."""
        table, levels = ldm_code_table(path)
        if table.shape[1] != self.code_table.shape[1]:  # other number of levels: new code MLP
            first = self.model.code_mlp[0]
            self.model.code_mlp[0] = torch.nn.Linear(table.shape[1], first.out_features)
        self.code_table = table.to(self.code_table.device)
        self.hparams["fsq_levels"] = levels  # the LDM's levels win (saved for load_idm)

    # -- inputs --------------------------------------------------------------------------------
    def _pixels(self, frames: torch.Tensor) -> torch.Tensor:
        """uint8 [0, 255] or float [0, 1] frames [B, 3, S, S] -> float in [-1, 1], resized."""
        x = frames.float() / 255.0 if frames.dtype == torch.uint8 else frames.float()
        size = self.hparams.input_size
        if size is not None and x.shape[-1] != size:
            x = F.interpolate(
                x, size=(size, size), mode="bilinear", antialias=True, align_corners=False
            )
        return x * 2.0 - 1.0

    def codes_of(self, ids: torch.Tensor) -> torch.Tensor:
        """LDM code ids [B, H] -> FSQ code vectors [B, H, len(levels)]."""
        ids = ids.long()
        if ids.numel() and (ids.min() < 0 or ids.max() >= self.code_table.shape[0]):
            raise ValueError(
                f"code ids span {int(ids.min())}..{int(ids.max())}, outside the "
                f"codebook 0..{self.code_table.shape[0] - 1} of levels "
                f"{self.hparams.fsq_levels}"
            )
        return self.code_table[ids]

    def forward(
        self,
        next_frame: torch.Tensor,
        codes: torch.Tensor,
        current_frame: torch.Tensor | None = None,
        robot_obs: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Raw outputs [B, out_dim] (Go logits; robot: 6 values and the gripper logit);
        ``robot_obs`` [B, 15]: the robot state at x_t (``proprio: true`` only)."""
        state = None
        if self.hparams.get("proprio", False):
            if robot_obs is None:
                raise ValueError(
                    "this IDM reads the robot state (proprio: true): pass robot_obs [B, 15] "
                    "(TabletopEnv's observation['robot_obs'] at the current frame)"
                )
            state = proprio_features(robot_obs.to(self.device))
        x = self._pixels(next_frame)
        if self.hparams.stack_current:
            if current_frame is None:
                raise ValueError(
                    "this IDM stacks the current frame (stack_current: true): pass "
                    "current_frame [B, 3, S, S]"
                )
            x = torch.cat([self._pixels(current_frame), x], dim=1)
        return self.model(x, self.codes_of(codes), state)

    # -- public API ----------------------------------------------------------------------------
    @torch.no_grad()
    def predict_move(
        self,
        next_frame: torch.Tensor,
        codes: torch.Tensor,
        current_frame: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Go: next frame [B, 3, S, S] (uint8, or float in [0, 1]), code ids [B, H] and, when
        stacked, the current frame -> move logits [B, board_size**2 + 1] (last class: pass)."""
        if self.hparams.domain != "go":
            raise ValueError("predict_move is for the Go IDM; this one is domain='robot'")
        return self(next_frame, codes, current_frame)

    @torch.no_grad()
    def predict_action(
        self,
        next_frame: torch.Tensor,
        codes: torch.Tensor,
        current_frame: torch.Tensor | None = None,
        robot_obs: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Robot: -> the 7-D relative action [B, 7] (gripper +1 open / -1 close); ``robot_obs``
        [B, 15] with ``proprio``."""
        if self.hparams.domain != "robot":
            raise ValueError("predict_action is for the robot IDM; this one is domain='go'")
        return self.predict_chunk(next_frame, codes, current_frame, robot_obs)[:, 0]

    @torch.no_grad()
    def predict_chunk(
        self,
        next_frame: torch.Tensor,
        codes: torch.Tensor,
        current_frame: torch.Tensor | None = None,
        robot_obs: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Robot: -> the next ``chunk`` actions [B, chunk, 7] (gripper +1 open / -1 close)."""
        if self.hparams.domain != "robot":
            raise ValueError("predict_chunk is for the robot IDM; this one is domain='go'")
        out = rearrange(
            self(next_frame, codes, current_frame, robot_obs), "b (c a) -> b c a", a=GRIPPER + 1
        )
        out[..., GRIPPER] = torch.where(out[..., GRIPPER] > 0, 1.0, -1.0)
        return out

    @torch.no_grad()
    def score(
        self,
        next_frame: torch.Tensor,
        codes: torch.Tensor,
        target: torch.Tensor,
        current_frame: torch.Tensor | None = None,
        robot_obs: torch.Tensor | None = None,
    ) -> dict[str, float]:
        """Metrics of one batch of inputs from anywhere (e.g. AR-generated frame and codes):
        Go ``move_accuracy``; robot ``mse_<dim>`` and ``gripper_accuracy``."""
        if self.hparams.domain == "go":
            pred = self.predict_move(next_frame, codes, current_frame).argmax(-1)
            return {"move_accuracy": (pred == target.to(pred.device)).float().mean().item()}
        pred = self.predict_action(next_frame, codes, current_frame, robot_obs)
        target = target[:, 0] if target.dim() == 3 else target  # a chunk: its first action
        err = (pred[:, :GRIPPER] - target[:, :GRIPPER].to(pred)) ** 2
        out = {f"mse_{n}": v.item() for n, v in zip(CONTINUOUS_NAMES, err.mean(0))}
        grip = (pred[:, GRIPPER] > 0) == (target[:, GRIPPER].to(pred) > 0)
        out["gripper_accuracy"] = grip.float().mean().item()
        return out

    # -- training ------------------------------------------------------------------------------
    def _loss(self, out: torch.Tensor, batch: dict[str, Any]) -> torch.Tensor:
        if self.hparams.domain == "go":
            return F.cross_entropy(out, batch["move"])
        act = metrics.chunked_labels(batch["action"].float(), self.hparams.chunk)
        return metrics.robot_loss(
            rearrange(out, "b (c a) -> b c a", a=GRIPPER + 1), act, self.hparams.gripper_loss
        )

    def _outputs(self, batch: dict[str, Any], generated: int = 0) -> torch.Tensor:
        """Outputs for a batch; its first ``generated`` rows get the AR's next frame and codes."""
        frames = batch["frames"]  # uint8 [B, 2, 3, S, S]: x_t, x_{t+1}
        nxt, codes = frames[:, 1], batch["codes"]
        if generated and self._generated is not None:
            g_next, g_codes = self._generated(batch["__key__"][:generated], frames[:generated, 0])
            nxt = torch.cat([g_next, nxt[generated:]])
            codes = torch.cat([g_codes.to(codes.dtype), codes[generated:]])
        return self(nxt, codes, frames[:, 0], batch.get("robot_obs"))

    def training_step(self, batch: dict[str, Any], batch_idx: int) -> torch.Tensor | None:
        k = round(self.hparams.generated_fraction * batch["frames"].shape[0])  # shuffled rows
        k = k if self._generated is not None else 0
        if k and self.hparams.generated_target == "consistent":  # only the kept rows go forward
            keep = consistent_rows(self._generated, batch, k)
            if not keep.any():  # generated rows only, none consistent: nothing to learn from
                return None  # Lightning skips the step
            batch, k = select_rows(batch, keep), int(keep[:k].sum())
        still = round(self.hparams.still_fraction * batch["frames"].shape[0])
        still = min(still, batch["frames"].shape[0] - k)
        batch = still_rows(batch, still, self.out_dim - 1)
        swap = round(self.hparams.swap_codes_fraction * batch["frames"].shape[0])
        batch = swapped_code_rows(batch, k, min(swap, batch["frames"].shape[0] - k - still))
        loss = self._loss(self._outputs(batch, k), batch)
        self.log("train/loss", loss, prog_bar=True, batch_size=batch["frames"].shape[0])
        value = loss.item()
        self._train_loss = [self._train_loss[0] if self._train_loss else value, value]
        return loss

    def validation_step(self, batch: dict[str, Any], batch_idx: int) -> None:
        out = self._outputs(batch)
        loss = self._loss(out, batch)
        self.val_loss.update(loss.detach().reshape(1, 1).expand(out.shape[0], 1))
        self.log("val/loss", loss, prog_bar=True, batch_size=out.shape[0])
        if self.hparams.domain == "go":
            hit = out.argmax(-1) == batch["move"]
            self.acc.update(hit.float()[:, None])
            if self._generated is not None:
                gen = self._outputs(batch, generated=out.shape[0])
                self.gen_acc.update((gen.argmax(-1) == batch["move"]).float()[:, None])
            read = self._reader(batch["frames"])
            if read is not None:
                self.reader_acc.update((read.to(out.device) == batch["move"]).float()[:, None])
        else:
            act = metrics.chunked_labels(batch["action"].float(), self.hparams.chunk)[:, 0]
            out = out[:, : GRIPPER + 1]
            pred = out.detach().clone()
            if self.hparams.gripper_loss == "bce":
                pred[:, GRIPPER] = torch.where(pred[:, GRIPPER] > 0, 1.0, -1.0)
            self.sq_err.update((pred - act) ** 2)
            self.grip_acc.update(((out[:, GRIPPER] > 0) == (act[:, GRIPPER] > 0)).float()[:, None])
            if self._generated is not None:
                gen = self._outputs(batch, generated=out.shape[0])[:, :GRIPPER]
                self.gen_err.update(((gen - act[:, :GRIPPER]) ** 2).mean(1, keepdim=True))

    def _reader(self, frames: torch.Tensor) -> torch.Tensor | None:
        """The release's pixel reader on the true x_t, x_{t+1} (the baseline), or None with the
        reason kept in ``self._reader_note`` when it cannot run (e.g. frames too small)."""
        if not self.hparams.reader_baseline or self._reader_note is not None:
            return None
        try:
            from videoworld.idm.reader import reader_moves

            return reader_moves(frames[:, 0], frames[:, 1], self.hparams.board_size)
        except (ImportError, ValueError) as err:
            self._reader_note = f"reader baseline not run: {err}"
            return None

    def on_validation_epoch_end(self) -> None:
        val: dict[str, Any] = {
            "loss": self.val_loss.compute().item(),
            "samples": int(self.val_loss.n.item()),
        }
        if self.hparams.domain == "go":
            sums = (self.acc, self.reader_acc, self.gen_acc)
            record, logs = go_summary(*sums, self._reader_note)
        else:
            sums = (self.sq_err, self.grip_acc, self.gen_err)
            record, logs = robot_summary(*sums)
        val.update(record)
        for name, value in logs.items():
            self.log(name, value)
        for m in (*sums, self.val_loss):
            m.reset()
        if not self.trainer.sanity_checking:
            self._write_metrics(val)

    def _labelled_summary(self) -> dict[str, Any] | None:
        dm = getattr(self.trainer, "datamodule", None)
        return dm.labelled_subset()["summary"] if hasattr(dm, "labelled_subset") else None

    def on_fit_start(self) -> None:
        summary = self._labelled_summary()
        if summary is not None and self.logger is not None:
            self.logger.log_hyperparams({f"data/{k}": v for k, v in summary.items()})
        dm = getattr(self.trainer, "datamodule", None)
        if isinstance(self._generated, GeneratedInputs) and hasattr(dm, "dataset"):
            # the AR's inputs for every labelled train sample and val sample, once, in large
            # batches (the steps would otherwise generate them a few rows at a time)
            splits = [(dm.hparams.val_split, False)]
            if not dm.hparams.get("resampled", False):  # a resampled train stream never ends
                splits.append((dm.hparams.train_split, True))
            for split, train in splits:
                self._generated.prefetch(dm.dataset(split, train))

    def _write_metrics(self, val: dict[str, Any]) -> None:
        if self.trainer.is_global_zero and self.trainer.log_dir is not None:
            path = Path(self.trainer.log_dir) / metrics.METRICS_FILE
            metrics.write_metrics(path, self, self._labelled_summary(), val)

    def configure_optimizers(self) -> torch.optim.Optimizer:
        fused = self.device.type in ("cpu", "cuda")  # one kernel per step: ~6x faster on CPU
        return torch.optim.AdamW(
            self.parameters(),
            lr=self.hparams.lr,
            weight_decay=self.hparams.weight_decay,
            fused=fused or None,
        )


def load_idm(path: Path | str, map_location: str = "cpu") -> IDMModule:
    """Load a trained IDM for inference (its code table is in the checkpoint: no LDM needed)."""
    if not Path(path).is_file():
        raise FileNotFoundError(f"IDM checkpoint {path} not found: run 'make idm' first")
    return IDMModule.load_from_checkpoint(path, map_location=map_location, ldm_ckpt=None).eval()
