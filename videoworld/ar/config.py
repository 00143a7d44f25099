"""Configuration groups of the AR stage (the model's sizes live in :mod:`videoworld.ar.model`)."""

from __future__ import annotations

from dataclasses import dataclass

import torch

DOMAINS = ("go", "robot")


@dataclass(frozen=True)
class LayoutConfig:
    """What the sequences hold: sizes of the upstream vocabularies and of one step."""

    domain: str = "go"
    """``go`` (one move per sequence) or ``robot`` (K steps with an instruction)"""
    frame_vocab: int = 64000
    """frame token ids: the tokenizer's ``codebook_size``"""
    code_vocab: int = 64000
    """latent code ids: the LDM's ``num_codes``"""
    H: int = 5
    """latent codes per step: the LDM's H"""
    grid: tuple[int, int] = (4, 4)
    """tokens of one image, (h, w): the tokenizer's ``grid``"""
    cameras: int = 1
    """images per step (robot: static + gripper = 2)"""
    steps: int = 10
    """robot: K, the steps of history in a sequence"""
    words: tuple[str, ...] = ()
    """robot: the instruction word vocabulary (built from the training instructions)"""
    max_words: int = 16
    """robot: instruction length in words (longer ones are cut)"""

    @property
    def tokens_per_frame(self) -> int:
        return self.cameras * self.grid[0] * self.grid[1]


@dataclass(frozen=True)
class OptimConfig:
    """AdamW with linear warm-up then linear decay (Table A.1's "WarmupDecayLR")."""

    lr: float = 3e-5
    """peak learning rate (Table A.1: 3e-5)"""
    betas: tuple[float, float] = (0.9, 0.98)
    """AdamW betas (Table A.1)"""
    weight_decay: float = 0.0
    """AdamW weight decay on matrices (Table A.1: 0)"""
    warmup_steps: int = 30000
    """linear warm-up steps (Table A.1: 3e4)"""
    decay_steps: int = 0
    """step at which the decay ends; 0 = the trainer's max_steps"""
    min_lr_ratio: float = 0.0
    """learning rate at the end of the decay, as a share of lr"""

    def optimizers(self, params: list, max_steps: int) -> dict:
        """AdamW over ``params`` (weight decay on matrices only) and its schedule, stepped per
        step, as ``configure_optimizers`` returns them; the decay ends at ``decay_steps``, or at
        ``max_steps`` (the trainer's) when that is 0."""
        groups = [
            {"params": [p for p in params if p.dim() >= 2], "weight_decay": self.weight_decay},
            {"params": [p for p in params if p.dim() < 2], "weight_decay": 0.0},
        ]
        opt = torch.optim.AdamW(groups, lr=self.lr, betas=tuple(self.betas))
        end = self.decay_steps or max(max_steps, 0)

        def factor(step: int) -> float:
            if step < self.warmup_steps:
                return (step + 1) / self.warmup_steps
            if end <= self.warmup_steps:
                return 1.0
            frac = min(1.0, (step - self.warmup_steps) / (end - self.warmup_steps))
            return 1.0 - (1.0 - self.min_lr_ratio) * frac

        sched = torch.optim.lr_scheduler.LambdaLR(opt, factor)
        return {"optimizer": opt, "lr_scheduler": {"scheduler": sched, "interval": "step"}}


def as_dataclass(cls, value):
    """Accept a dataclass instance or its fields as a dict (how checkpoints store them)."""
    if isinstance(value, cls):
        return value
    fields = dict(value)
    for key in ("grid", "betas", "words"):
        if key in fields and isinstance(fields[key], list):
            fields[key] = tuple(fields[key])
    return cls(**fields)


def check_history(k: int, steps: int, exact: bool) -> None:
    """A robot batch's history length ``k`` against the layout's ``steps`` K (training windows
    must have exactly K steps; a closed loop may feed fewer)."""
    if k > steps or (exact and k != steps):
        raise ValueError(
            f"robot windows of {k} steps do not fit layout.steps={steps}: set "
            f"data.init_args.steps to {steps} (the history length K of model.init_args.layout)"
        )
