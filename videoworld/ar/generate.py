"""Batched, constrained generation for the AR transformer (paper Sec. 3.3 / 3.4 inference).

A layout gives a *template* of slots to fill after the context (see
:meth:`videoworld.ar.vocab.GoLayout.template`): forced specials are fed without sampling, free
slots are sampled within their id range only (frame positions from frame ids, code positions from
code ids), so an output never leaves its range. Consecutive forced tokens are fed in one forward
call; with the KV cache each free slot costs one forward of the new tokens only. ``use_cache=False``
recomputes the whole sequence at every slot (the reference the benchmark compares against).

Greedy decoding can also take a *draft* (speculative decoding with a guess instead of a draft
model): for Go the guess for the next frame is the current frame, which a move changes in a few
tokens only. A run of drafted slots is fed in one forward call; the greedy choices are checked
against the draft and the cache is rolled back to the first disagreement, so the result is the
greedy result. Runs are fed in blocks of at most ``DRAFT_BLOCK`` slots. Each row's greedy id at
its own first disagreement replaces its guess there, so rows of a batch that disagree at
different slots are mended in the same forward calls: about one call per disagreement *within a
row*, not one per disagreement anywhere in the batch.

:func:`branch_first_free` enumerates instead of sampling: it takes the k most likely ids of the
first free slot (for Go, the first code z^1, which names the move) with their log-probabilities,
and :func:`generate_branched` then decodes the rest greedily once per branch. The branches share
one forward pass over the prefix: its KV cache is repeated once per branch.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch

from videoworld.ar.model import KVCache, Transformer
from videoworld.ar.vocab import Slot

# drafted slots fed in one forward call at most: a wrong guess re-feeds the rest of its block, so
# short blocks waste less. `python -m benchmarks.go_draft_block` (8 rows: a board's symmetries,
# 1 thread, session 21's main-job AR): 173-232 ms a move unbounded, 136-222 at 16, 126-139 at 8,
# 137-151 at 4.
DRAFT_BLOCK = 8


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
    draft: torch.Tensor | None = None,
    cache: KVCache | None = None,
) -> torch.Tensor:
    """Fill ``template`` after ``prefix`` [B, P] for every row of the batch -> ids [B, len(template)].

    ``draft`` [B, len(template)]: guessed ids (-1 = no guess) checked in blocks; used by greedy
    decoding with the cache only (the output is the same, see the module docstring). ``cache``:
    one that already holds the positions before ``prefix`` for every row (``prefix`` is then
    only the tokens after them, at least one), e.g. from :func:`branch_first_free`."""
    if cache is not None and not use_cache:
        raise ValueError("a cache was given with use_cache=False: pass one or the other")
    if draft is not None and sampling.temperature <= 0 and use_cache:
        return _generate_drafted(model, prefix, template, draft, words, cache)
    b = prefix.shape[0]
    if use_cache and cache is None:
        cache = model.new_cache()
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


@torch.inference_mode()
def first_free_logprobs(
    model: Transformer,
    prefix: torch.Tensor,
    template: Sequence[Slot],
    words: torch.Tensor | None = None,
    cache: KVCache | None = None,
) -> tuple[torch.Tensor, torch.Tensor, int]:
    """The log-probabilities [B, hi - lo] of every id of the first free slot of ``template``
    after ``prefix`` [B, P] (for Go, the move code z^1), within the slot's range. An empty
    ``cache`` given is left holding the prefix and the forced slots.

    Returns ``forced`` (the ids of the template's forced slots before it), the log-probabilities,
    and the free slot's index j in ``template``."""
    free = [j for j, slot in enumerate(template) if slot.forced is None]
    if not free:
        raise ValueError("the template has no free slot to branch on")
    j, b = free[0], prefix.shape[0]
    slot = template[j]
    forced = torch.tensor([s.forced for s in template[:j]], dtype=torch.long, device=prefix.device)
    ctx = torch.cat([prefix, forced.expand(b, -1)], dim=1)
    logp = torch.log_softmax(
        model.logits(model(ctx, cache=cache, words=words)[:, -1], slot.lo, slot.hi).float(), -1
    )
    return forced, logp, j


@torch.inference_mode()
def branch_first_free(
    model: Transformer,
    prefix: torch.Tensor,
    template: Sequence[Slot],
    k: int,
    words: torch.Tensor | None = None,
    cache: KVCache | None = None,
) -> tuple[torch.Tensor, torch.Tensor, int]:
    """The ``k`` most likely ids of the first free slot of ``template`` after ``prefix`` [B, P].

    Returns ``head`` [B * k, j + 1] (the forced slots before it, then its id: row ``b * k + i``
    is row b's i-th most likely id), ``logprob`` [B, k] of those ids within the slot's range, and
    the number of template slots ``head`` fills (j + 1): continue with ``template[j + 1:]``
    after ``cat(prefix.repeat_interleave(k, 0), head)``. With an empty ``cache`` given, it is
    left holding every row's prefix and forced slots ``k`` times (B * k rows), so the
    continuation is ``generate(..., head[:, -1:], template[j + 1:], cache=cache)``: the k
    branches share one forward pass over the prefix."""
    forced, logp, j = first_free_logprobs(model, prefix, template, words, cache)
    if not 1 <= k <= logp.shape[-1]:
        raise ValueError(f"branch k must be in 1..{logp.shape[-1]} (ids of the slot), got {k}")
    b = prefix.shape[0]
    top = logp.topk(k, dim=-1)
    head = torch.cat(
        [forced.expand(b * k, -1), (top.indices.reshape(-1, 1) + template[j].lo)], dim=1
    )
    if cache is not None:
        cache.repeat_interleave(k)
    return head, top.values, j + 1


@torch.inference_mode()
def generate_branched(
    model: Transformer,
    prefix: torch.Tensor,
    template: Sequence[Slot],
    k: int,
    use_cache: bool = True,
    draft: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """The ``k`` most likely ids of the first free slot (:func:`branch_first_free`), each
    continued greedily -> ids [B * k, len(template)] (row ``b * k + i``: row b's i-th branch) and
    their ``logprob`` [B, k]. With the cache the branches share one forward pass over
    ``prefix``; ``draft`` [B, len(template)] is each row's guess, checked in every branch."""
    cache = model.new_cache() if use_cache else None
    head, logprob, filled = branch_first_free(model, prefix, template, k, None, cache)
    feed = [head[:, -1:]] if use_cache else [prefix.repeat_interleave(k, 0), head]
    if draft is not None:
        draft = draft.repeat_interleave(k, 0)[:, filled:]
    rest = generate(
        model, torch.cat(feed, 1), template[filled:], use_cache=use_cache, draft=draft, cache=cache
    )
    return torch.cat([head, rest], dim=1), logprob


def _greedy(model: Transformer, hidden: torch.Tensor, slot: Slot) -> torch.Tensor:
    """The greedy id [B] of ``slot`` from the hidden state [B, D] that predicts it."""
    if slot.forced is not None:
        return torch.full(hidden.shape[:1], slot.forced, dtype=torch.long, device=hidden.device)
    return model.logits(hidden, slot.lo, slot.hi).argmax(dim=-1) + slot.lo


def _greedy_run(model: Transformer, hidden: torch.Tensor, slots: Sequence[Slot]) -> torch.Tensor:
    """The greedy ids [B, R] of ``slots`` (R of them) from ``hidden`` [B, >= R, D], whose
    position k predicts ``slots[k]``: one head product per run of slots that share an id range,
    not one per slot (the ids of :func:`_greedy` slot by slot)."""
    out = torch.empty((hidden.shape[0], len(slots)), dtype=torch.long, device=hidden.device)
    start = 0
    while start < len(slots):
        slot, end = slots[start], start + 1
        key = (slot.forced, slot.lo, slot.hi)
        while end < len(slots) and (slots[end].forced, slots[end].lo, slots[end].hi) == key:
            end += 1
        if slot.forced is not None:
            out[:, start:end] = slot.forced
        else:
            logits = model.logits(hidden[:, start:end], slot.lo, slot.hi)
            out[:, start:end] = logits.argmax(dim=-1) + slot.lo
        start = end
    return out


def _generate_drafted(
    model: Transformer,
    prefix: torch.Tensor,
    template: Sequence[Slot],
    draft: torch.Tensor,
    words: torch.Tensor | None,
    cache: KVCache | None = None,
) -> torch.Tensor:
    """Greedy decoding that checks ``draft`` in blocks (see :func:`generate`)."""
    n = len(template)
    if draft.shape != (prefix.shape[0], n):
        raise ValueError(f"draft has shape {tuple(draft.shape)}, expected {(prefix.shape[0], n)}")
    guess = draft.clone()
    for j, slot in enumerate(template):  # forced specials are always right
        if slot.forced is not None:
            guess[:, j] = slot.forced
    cache = model.new_cache() if cache is None else cache
    out = torch.empty_like(guess)
    nxt = model(prefix, cache=cache, words=words)[:, -1]  # predicts slot m
    m = 0  # slots 0..m-1 are final and in the cache
    while m < n:
        out[:, m] = _greedy(model, nxt, template[m])
        end = m + 1  # feed slot m and the guessed run after it
        while end < n and end - m < DRAFT_BLOCK and bool((guess[:, end] >= 0).all()):
            end += 1
        base = cache.pos
        hidden = model(torch.cat([out[:, m : m + 1], guess[:, m + 1 : end]], 1), cache, words)
        m += 1
        if end == m:
            nxt = hidden[:, 0]
            continue
        # hidden[:, k] predicts slot m + k: the greedy ids of the whole run at once
        pred = _greedy_run(model, hidden, template[m:end])
        wrong = pred != guess[:, m:end]  # [B, run]
        rows = wrong.any(1).nonzero().squeeze(1)
        if not len(rows):
            out[:, m:end] = pred
            nxt, m = hidden[:, -1], end
            continue
        # each row's first wrong slot: its prediction there saw only right ids before it, so it
        # is that row's greedy id and becomes its guess; the draft after it stays. The rows'
        # disagreements at different slots are thus mended in the same forward calls.
        at = wrong[rows].float().argmax(1)
        guess[rows, m + at] = pred[rows, at]
        first = int(at.min())  # the batch's first wrong slot: drop it and what follows it
        out[:, m : m + first] = pred[:, :first]
        cache.pos = base + first + 1
        nxt, m = hidden[:, first], m + first
    return out
