"""The action-supervised "Transformer oracle" of the paper's Table 2 (a baseline, not a VideoWorld stage).

Same Llama-style backbone as the AR stage (:class:`videoworld.ar.model.Transformer`), same robot
sequence of K steps ``<instr> <im_start> [frame tokens] <im_end>`` (the layout of
:class:`~videoworld.ar.vocab.RobotLayout` with ``predict: video``, i.e. without codes), but the
training signal is the expert's action: a linear head on the hidden state at each step's
``<im_end>`` regresses the 7-D relative action of that step (MSE on xyz/Euler, binary
cross-entropy on the gripper, as the robot IDM); with ``action_space: target`` the xyz outputs
are instead the controller's TCP target after the step (CALVIN's absolute ``actions``), which the
closed loop steps towards at most 2 cm at a time. With ``chunk`` > 1 it regresses the next
``chunk`` actions from each step (action chunking, Zhao et al., 2023, "ACT"), and the closed loop
executes the temporal ensemble of the chunks that cover the current step
(:class:`~videoworld.evaluate.robot_agent.OracleAgent`). With ``proprio`` each step's
``<im_end>`` input also gets a linear embedding of the robot's own state (CALVIN's
``robot_obs``: TCP position, Euler angles as sine/cosine, gripper width and last gripper command),
as CALVIN's policies read it (off by default: with a state history it did worse at Push,
``docs/BENCHMARKS.md``); ``proprio_history: false`` gives the state of the current (last) step
only, so that the policy cannot read its previous actions off the state history (behaviour
cloning's "copycat" shortcut, Wen et al., 2020). It reads action labels on every training
episode (``OracleRobotData``): the upper reference that VideoWorld, trained without labels except
for its small IDM subset, is compared against. Same config sizes and step budget as the AR.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict
from pathlib import Path

import lightning as L
import torch
import torch.nn.functional as F
from einops import rearrange
from torch import nn

from videoworld.ar.config import LayoutConfig, OptimConfig, as_dataclass, check_history
from videoworld.ar.model import Transformer, TransformerConfig
from videoworld.ar.robot_data import ACTION_SPACES
from videoworld.ar.vocab import FRAME, IM_END, INSTR, RobotLayout, Vocab, WordVocab
from videoworld.envs.proprio import PROPRIO_DIM, ROBOT_OBS_DIM, proprio_features

ACTION_DIM, GRIPPER = 7, 6


def to_action(out: torch.Tensor) -> torch.Tensor:
    """Raw outputs [..., 7] -> env actions: xyz/Euler clamped to [-1, 1], the gripper logit to +-1."""
    out = out.clone()
    out[..., :GRIPPER] = out[..., :GRIPPER].clamp(-1, 1)
    out[..., GRIPPER] = torch.where(out[..., GRIPPER] > 0, 1.0, -1.0)
    return out


DEFAULT_MODEL, DEFAULT_LAYOUT, DEFAULT_OPTIM = (
    TransformerConfig(),
    LayoutConfig(domain="robot"),
    OptimConfig(),
)


class OracleModule(L.LightningModule):
    """Action-supervised transformer oracle (Table 2's "Transformer oracle").

    Args:
        model: decoder sizes (use the AR config's).
        layout: frame vocabulary, grid, K (``steps``) and instruction words (``code_vocab``/``H``
            are ignored: no codes).
        optim: AdamW and its warm-up/decay schedule (as the AR stage).
        gripper_weight: weight of the gripper's binary cross-entropy against the MSE.
        chunk: actions regressed from each step (1 = that step's only; at most the clips' H).
        proprio: each step's ``<im_end>`` also reads the robot state (``robot_obs``).
        proprio_history: with ``proprio``, the state of every step of the history (``True``)
            or of the last step only (``False``; the earlier steps see frames only).
        action_space: what the xyz outputs are: ``relative`` (CALVIN's ``rel_actions``, steps of
            at most 2 cm) or ``target`` (the controller's TCP target after the step, CALVIN's
            absolute ``actions``, in the units of
            :func:`~videoworld.envs.tabletop.target_to_unit`; the closed loop steps towards it at
            most 2 cm at a time). Euler and gripper stay relative.
        code_levels: the tokenizer's FSQ levels: each frame token's input embedding also gets a
            learned linear map of its id's FSQ code vector (the implicit codebook), so that ids
            with near code values start near (``None``: the embedding per id only).
        ensemble_decay: the closed loop averages the predictions for the current step made by
            the last ``chunk`` calls, the j-th oldest weighted by ``exp(-ensemble_decay * j)``
            (ACT's ``m``: 0 = a plain mean; large = the oldest chunk only).
    """

    def __init__(
        self,
        model: TransformerConfig = DEFAULT_MODEL,
        layout: LayoutConfig = DEFAULT_LAYOUT,
        optim: OptimConfig = DEFAULT_OPTIM,
        gripper_weight: float = 0.1,
        chunk: int = 1,
        ensemble_decay: float = 0.01,
        proprio: bool = False,
        proprio_history: bool = True,
        action_space: str = "relative",
        code_levels: list[int] | None = None,
    ) -> None:
        super().__init__()
        model, layout = as_dataclass(TransformerConfig, model), as_dataclass(LayoutConfig, layout)
        optim = as_dataclass(OptimConfig, optim)
        self.save_hyperparameters()
        self.hparams.update(
            model=json.loads(json.dumps(asdict(model))),
            layout=json.loads(json.dumps(asdict(layout))),
            optim=json.loads(json.dumps(asdict(optim))),
        )
        if layout.domain != "robot":
            raise ValueError(
                f"the oracle is a robot baseline: set layout.domain: robot (got {layout.domain!r})"
            )
        self.cfg, self.optim_cfg = layout, optim
        self.vocab = Vocab(layout.frame_vocab, 0)
        self.layout = RobotLayout(
            self.vocab, layout.H, layout.tokens_per_frame, layout.steps, "video"
        )
        if self.layout.seq_len > model.max_seq_len:
            raise ValueError(
                f"sequences have {self.layout.seq_len} positions > model.max_seq_len {model.max_seq_len}"
            )
        self.words = WordVocab(layout.words)
        self.net = Transformer(model, self.vocab.size, len(self.words), INSTR)
        if chunk < 1:
            raise ValueError(f"chunk must be >= 1 (actions per step), got {chunk}")
        if action_space not in ACTION_SPACES:
            raise ValueError(f"action_space {action_space!r} is not known: use {ACTION_SPACES}")
        self.chunk = chunk
        self.action_head = nn.Linear(model.d_model, chunk * ACTION_DIM)
        self.proprio = nn.Linear(PROPRIO_DIM, model.d_model) if proprio else None
        self.code_proj = None
        if code_levels is not None:  # each frame id's FSQ code vector, a fixed table [V, D]
            from vector_quantize_pytorch import FSQ

            if math.prod(code_levels) != layout.frame_vocab:
                raise ValueError(
                    f"code_levels {code_levels} make {math.prod(code_levels)} ids, "
                    f"layout.frame_vocab is {layout.frame_vocab}: use the tokenizer's levels (its "
                    f"config's model.init_args.levels)"
                )
            table = FSQ(levels=list(code_levels)).indices_to_codes(torch.arange(layout.frame_vocab))
            self.register_buffer("code_table", table.float(), persistent=False)
            self.code_proj = nn.Linear(len(code_levels), model.d_model)
        # the <im_end> position of every step: its hidden state has seen the step's whole frame
        self.register_buffer(
            "act_pos",
            torch.tensor([i for i, f in enumerate(self.layout.forced) if f == IM_END]),
            persistent=False,
        )

    def forward(
        self, tokens: torch.Tensor, instruction: list[str], robot_obs: torch.Tensor | None = None
    ) -> torch.Tensor:
        """``tokens`` [B, k, h, w] (k <= K), ``robot_obs`` [B, k, 15] (with ``proprio``) -> raw
        action outputs [B, k, chunk, 7] (gripper as a logit): from each step, its action and the
        ``chunk - 1`` after it."""
        check_history(tokens.shape[1], self.cfg.steps, exact=self.training)
        tokens = rearrange(tokens.to(self.device).long(), "b k ... -> b k (...)")
        ids = self.layout.build(tokens)
        words = self.words.encode(instruction, self.cfg.max_words).to(self.device)
        pos = self.act_pos[: tokens.shape[1]]
        extra = None
        if self.proprio is not None:
            if robot_obs is None or tuple(robot_obs.shape[:2]) != tuple(tokens.shape[:2]):
                got = None if robot_obs is None else tuple(robot_obs.shape)
                raise ValueError(
                    f"this oracle reads proprioception (proprio: true): pass robot_obs "
                    f"[B, k, {ROBOT_OBS_DIM}] for tokens {tuple(tokens.shape[:2])}, got {got} "
                    f"(data: OracleRobotData(proprio=True))"
                )
            state = self.proprio(proprio_features(robot_obs.to(self.device)))  # [B, k, d]
            extra = state.new_zeros((*ids.shape, state.shape[-1]))
            if self.hparams.proprio_history:
                extra[:, pos] = state
            else:  # the current state only: no previous states to copy actions from
                extra[:, pos[-1]] = state[:, -1]
        if self.code_proj is not None:
            lo, hi = self.vocab.range(FRAME)
            frame = (ids >= lo) & (ids < hi)
            vec = self.code_table[(ids - lo).clamp(0, hi - lo - 1)]
            codes = self.code_proj(vec) * frame[..., None]
            extra = codes if extra is None else extra + codes
        hidden = self.net(ids, words=words, extra=extra)
        out = self.action_head(hidden[:, pos].float())
        return rearrange(out, "b k (c a) -> b k c a", c=self.chunk)

    @torch.no_grad()
    def predict_chunk(
        self, tokens: torch.Tensor, instruction: list[str], robot_obs: torch.Tensor | None = None
    ) -> torch.Tensor:
        """History ``tokens`` [B, k, h, w] (and ``robot_obs`` [B, k, 15] with ``proprio``) ->
        the raw chunk of its last step [B, chunk, 7] (relative xyz/Euler clamped to [-1, 1],
        target xyz as regressed, the gripper still a logit)."""
        was = self.training
        self.eval()
        out = self(tokens, instruction, robot_obs)[:, -1].clone()
        self.train(was)
        rel = 3 if self.hparams.action_space == "target" else 0  # target xyz is not clamped
        out[..., rel:GRIPPER] = out[..., rel:GRIPPER].clamp(-1, 1)
        return out

    @torch.no_grad()
    def predict_action(
        self, tokens: torch.Tensor, instruction: list[str], robot_obs: torch.Tensor | None = None
    ) -> torch.Tensor:
        """History ``tokens`` [B, k, h, w] -> the relative action of its last step [B, 7]
        (gripper +-1). A ``target`` oracle's xyz needs the env's current target to become an
        action (``videoworld.evaluate.robot_agent.OracleAgent.towards``)."""
        if self.hparams.action_space != "relative":
            raise ValueError(
                "predict_action gives relative actions; this oracle regresses TCP targets "
                "(action_space: target): use predict_chunk and OracleAgent.towards"
            )
        return to_action(self.predict_chunk(tokens, instruction, robot_obs)[:, 0])

    def loss(self, batch: dict) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        if int(batch["tokens"].max()) >= self.cfg.frame_vocab:
            raise ValueError(
                f"frame token id {int(batch['tokens'].max())} >= layout.frame_vocab "
                f"{self.cfg.frame_vocab}: set layout.frame_vocab to the tokenizer's codebook_size"
            )
        space = batch.get("action_space", ["relative"])[0]
        if space != self.hparams.action_space:
            raise ValueError(
                f"the batch's actions are in action_space {space!r}, the oracle regresses "
                f"{self.hparams.action_space!r}: set data.init_args.action_space to "
                f"model.init_args.action_space"
            )
        out = self(batch["tokens"], batch["instruction"], batch.get("robot_obs"))
        target = batch["actions"].float()
        if target.ndim == 3:  # [B, K, 7]: one action per step
            target = target[:, :, None]
        if target.shape[2] != self.chunk:
            raise ValueError(
                f"the batch has {target.shape[2]} actions per step, the oracle's chunk is "
                f"{self.chunk}: set data.init_args.chunk to model.init_args.chunk"
            )
        mse = F.mse_loss(out[..., :GRIPPER], target[..., :GRIPPER])
        bce = F.binary_cross_entropy_with_logits(
            out[..., GRIPPER], (target[..., GRIPPER] > 0).float()
        )
        acc = ((out[..., GRIPPER] > 0) == (target[..., GRIPPER] > 0)).float().mean()
        return mse + self.hparams.gripper_weight * bce, {
            "mse": mse.detach(),
            # the step's own action only: comparable between chunk sizes
            "mse_first": F.mse_loss(out[:, :, 0, :GRIPPER], target[:, :, 0, :GRIPPER]).detach(),
            "bce": bce.detach(),
            "gripper_acc": acc,
        }

    def training_step(self, batch: dict, batch_idx: int) -> torch.Tensor:
        loss, logs = self.loss(batch)
        bs = batch["tokens"].shape[0]
        self.log("train/loss", loss, prog_bar=True, batch_size=bs)
        self.log_dict({f"train/{k}": v for k, v in logs.items()}, batch_size=bs)
        return loss

    def validation_step(self, batch: dict, batch_idx: int) -> None:
        loss, logs = self.loss(batch)
        bs = batch["tokens"].shape[0]
        self.log("val/loss", loss, prog_bar=True, batch_size=bs)
        self.log_dict({f"val/{k}": v for k, v in logs.items()}, batch_size=bs)

    def on_validation_epoch_end(self) -> None:
        if self.trainer.sanity_checking or self.trainer.log_dir is None:
            return
        metrics = {
            k: float(v) for k, v in self.trainer.callback_metrics.items() if k.startswith("val/")
        }
        metrics["step"] = int(self.global_step)
        path = Path(self.trainer.log_dir) / "metrics.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(metrics, indent=1, sort_keys=True))

    def configure_optimizers(self):
        return self.optim_cfg.optimizers(list(self.parameters()), self.trainer.max_steps)
