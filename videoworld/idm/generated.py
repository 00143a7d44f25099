"""Closed-loop inputs for the Go IDM (issue 7, supplement A): the AR model's own next frame and codes.

In play the IDM never sees a true next frame: it gets the frame and the codes the AR transformer
generated from x_t. :class:`GeneratedInputs` produces exactly those for training and validation
samples (the frozen AR, greedy, from the tokens of x_t), so the IDM can be fine-tuned on them
(``generated_fraction`` of each training batch) and scored on them (``move_accuracy_generated``).
The AR is frozen and greedy, so each sample's inputs are generated once and kept by sample key.
Nothing here reads a label: the labels stay the IDM's own labelled subset.
"""

from __future__ import annotations

from pathlib import Path

import torch
from torch import Tensor


class GeneratedInputs:
    """The frozen VideoWorld AR model (with its tokenizer) as a source of IDM inputs.

    Args:
        ar_ckpt: checkpoint of a Go AR model that generates codes and the next frame
            (``predict: codes+video``) and knows its tokenizer (``tokenizer_ckpt``).
        batch_size: boards generated per call of the AR (bounds memory, not results).
    """

    def __init__(self, ar_ckpt: str | Path, batch_size: int = 64) -> None:
        from videoworld.ar.module import ARModule

        path = Path(ar_ckpt)
        if not path.is_file():
            raise FileNotFoundError(
                f"AR checkpoint {path} not found: run 'make ar' first "
                "(or set model.init_args.ar_ckpt null to train on true next frames only)"
            )
        self.ar = ARModule.load_from_checkpoint(path, map_location="cpu").eval()
        layout = self.ar.layout
        if self.ar.cfg.domain != "go" or not (layout.with_codes and layout.with_next):
            raise ValueError(
                f"ar_ckpt {path} must be a Go AR that generates codes and the next frame "
                f"(domain go, predict codes+video); it has domain {self.ar.cfg.domain!r}, "
                f"predict {self.ar.hparams.predict!r}"
            )
        if self.ar.tokenizer is None:
            raise ValueError(f"ar_ckpt {path} has no tokenizer_ckpt: it cannot read boards")
        self.batch_size = batch_size
        self._cache: dict[str, tuple[Tensor, Tensor]] = {}

    def __len__(self) -> int:
        return len(self._cache)

    @torch.no_grad()
    def __call__(self, keys: list[str], current: Tensor) -> tuple[Tensor, Tensor]:
        """Sample ``keys`` [B] and their current frames uint8 [B, 3, S, S] -> the AR's next frames
        uint8 [B, 3, S, S] and code ids [B, H], on ``current``'s device."""
        todo = [i for i, k in enumerate(keys) if k not in self._cache]
        for start in range(0, len(todo), self.batch_size):
            rows = todo[start : start + self.batch_size]
            frames = current[rows].cpu()
            gen = self.ar.generate_move(self.ar.tokenizer.encode(frames))
            nxt = (gen["next_frame"].clamp(0, 1) * 255).round().to(torch.uint8).cpu()
            for j, i in enumerate(rows):
                self._cache[keys[i]] = (nxt[j], gen["codes"][j].cpu())
        nxt = torch.stack([self._cache[k][0] for k in keys]).to(current.device)
        codes = torch.stack([self._cache[k][1] for k in keys]).to(current.device)
        return nxt, codes
