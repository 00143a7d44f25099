"""Batched, constrained generation for the AR transformer (paper Sec. 3.3 / 3.4 inference).

A layout gives a *template* of slots to fill after the context (see
:meth:`videoworld.ar.vocab.GoLayout.template`): forced specials are fed without sampling, free
slots are sampled within their id range only (frame positions from frame ids, code positions from
code ids), so an output never leaves its range. Consecutive forced tokens are fed in one forward
call; with the KV cache each free slot costs one forward of the new tokens only. ``use_cache=False``
recomputes the whole sequence at every slot (the reference the benchmark compares against).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch

from videoworld.ar.model import Transformer
from videoworld.ar.vocab import Slot


@dataclass(frozen=True)
class Sampling:
    """How free slots are drawn: ``temperature`` 0 is greedy (argmax); ``top_k`` > 0 keeps the k
    most likely ids of the slot's range before sampling."""

    temperature: float = 0.0
    top_k: int = 0


def sample(
    logits: torch.Tensor, sampling: Sampling, generator: torch.Generator | None = None
) -> torch.Tensor:
    """Draw one index per row of ``logits`` [B, V] (indices into the slot's range)."""
    if sampling.temperature <= 0:
        return logits.argmax(dim=-1)
    logits = logits.float() / sampling.temperature
    if 0 < sampling.top_k < logits.shape[-1]:
        kth = logits.topk(sampling.top_k, dim=-1).values[:, -1:]
        logits = logits.masked_fill(logits < kth, float("-inf"))
    probs = torch.softmax(logits, dim=-1)
    return torch.multinomial(probs, 1, generator=generator).squeeze(-1)


@torch.inference_mode()
def generate(
    model: Transformer,
    prefix: torch.Tensor,
    template: Sequence[Slot],
    sampling: Sampling = Sampling(),
    words: torch.Tensor | None = None,
    use_cache: bool = True,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """Fill ``template`` after ``prefix`` [B, P] for every row of the batch -> ids [B, len(template)]."""
    b = prefix.shape[0]
    cache = model.new_cache() if use_cache else None
    seq = prefix
    pending = prefix  # tokens not yet fed to the model (cache mode)
    out = []
    for slot in template:
        if slot.forced is not None:
            tok = torch.full((b, 1), slot.forced, dtype=torch.long, device=prefix.device)
        else:
            if use_cache:
                hidden = model(pending, cache=cache, words=words)[:, -1]
                pending = pending[:, :0]
            else:
                hidden = model(seq, words=words)[:, -1]
            idx = sample(model.logits(hidden, slot.lo, slot.hi), sampling, generator)
            tok = (idx + slot.lo).unsqueeze(1)
        out.append(tok)
        seq = torch.cat([seq, tok], dim=1)
        pending = torch.cat([pending, tok], dim=1)
    return torch.cat(out, dim=1)
