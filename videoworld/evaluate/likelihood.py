"""The ``likelihood`` mover: every legal move ranked by the AR's probability of its move code.

Paper Sec. 3.2 reads the first latent code z^1 as the move (in the main job's train shards the
most common move of a z^1 covers 99.8% of its clips, ``benchmarks.ar_codes --purity``). The IDM
mover reads one generated frame; this mover reads the AR's whole distribution over z^1 instead:

1. the AR gives log P(z^1 | x_t) over every code id (one forward of the board's prefix);
2. for each legal move m of the position (and the pass) the board after m is rendered as the
   video would show it (the mover kept as Black) and the frozen LDM names the move's code
   z^1(m) from the two frames ``(x_t, x_{t+1}(m))`` (its step-1 query sees frames 0 and 1 only);
3. move m scores log P(z^1 = z^1(m) | x_t).

The candidates are the AR's code ids in order of probability, as a sampler would try them: the
first proposal is the most likely code, and it is a *legal* first try only when that code is some
legal move's code (the engine counts the rest as illegal, so the legal rate keeps its meaning).
A code ranked r-th (0-based) is reached after r retries: a legal move whose code ranks beyond
``max_retries`` is not a candidate, and the agent passes when no legal stone is left within it
(with ``resample_pass`` a pass code is skipped like an illegal one).

What it reads: pixels, the AR and the LDM, both trained from video only, and the engine's
board, which the agent keeps anyway to check legality (the rules place the stone and lift the
captures; nothing here scores a move). A move whose code another legal move shares ties with it
(the first in board order wins). The video-only AR generates no codes and cannot use it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from einops import rearrange, repeat

from videoworld.ar.generate import first_free_logprobs
from videoworld.go.board import Board, Move
from videoworld.go.render import get_renderer

#: clips the LDM encodes in one call (memory stays under ~100 MB at 64 x 64)
LDM_CHUNK = 512


def after_frames(board: Board, image_size: int) -> tuple[list[Move], torch.Tensor]:
    """The legal moves of the side to move (the pass last) and the frame after each, uint8
    ``[M, 3, S, S]``, coloured as the agent sees the board (the mover as Black)."""
    from videoworld.evaluate.agent import as_black

    moves = board.legal_moves(include_pass=True)
    if not moves:
        raise ValueError("the game is over (two passes): there is no move to rank")
    grids = []
    for move in moves:
        after = board.copy()
        after.play(move)
        grids.append(as_black(after.grid, board.to_move))
    imgs = get_renderer(image_size, board.size).render_many(np.stack(grids))
    return moves, rearrange(torch.from_numpy(imgs), "m y x c -> m c y x").contiguous()


@torch.no_grad()
def move_code_scores(
    ar: Any,
    ldm: Any,
    frames: torch.Tensor,
    boards: Sequence[Board],
    tokens: torch.Tensor | None = None,
) -> list[dict[str, Any]]:
    """For each Black-to-move frame uint8 ``[B, 3, S, S]`` and its board: the legal ``moves``,
    their codes z^1 (``codes`` [M]), ``logprob`` [M] = log P(z^1(m) | x_t), ``rank`` [M] (how
    many code ids the AR finds more likely than the move's) and ``first_legal`` (the AR's most
    likely code is a legal move's code). ``tokens``: the frames' tokens, when the caller has
    them already."""
    if len(boards) != frames.shape[0]:
        raise ValueError(f"{frames.shape[0]} frames but {len(boards)} boards: give one per frame")
    if not ar.layout.with_codes:
        raise ValueError(
            "mover 'likelihood' reads the AR's move code z^1: this AR generates no codes "
            "(ldm: none); use mover: idm for it"
        )
    if tokens is None:
        tokens = ar.tokenizer.encode(frames.to(ar.device))
    prefix = ar.layout.prefix(rearrange(tokens.long(), "b h w -> b (h w)"))
    logp = first_free_logprobs(ar.net, prefix, ar.template)[1].cpu()  # [B, code_vocab]
    size = frames.shape[-1]
    moves, clips = [], []
    for i, board in enumerate(boards):
        legal, after = after_frames(board, size)
        moves.append(legal)
        before = repeat(frames[i].cpu(), "c y x -> m 1 c y x", m=len(legal))
        clips.append(torch.cat([before, after[:, None]], 1))
    clip = torch.cat(clips)
    codes = torch.cat(
        [ldm.codes(clip[s : s + LDM_CHUNK])[:, 0].cpu() for s in range(0, len(clip), LDM_CHUNK)]
    )
    out, start = [], 0
    for i, legal in enumerate(moves):
        z = codes[start : start + len(legal)]
        start += len(legal)
        lp = logp[i, z]
        rank = (logp[i][None, :] > lp[:, None]).sum(-1)
        out.append(
            {
                "moves": legal,
                "codes": z,
                "logprob": lp,
                "rank": rank,
                "first_legal": bool(rank.min() == 0),
            }
        )
    return out


def ranked_candidates(scores: dict[str, Any], max_retries: int) -> list[Move]:
    """The legal moves whose code ranks within the first ``1 + max_retries`` code ids, most
    likely first (ties in board order)."""
    order = sorted(range(len(scores["moves"])), key=lambda k: -float(scores["logprob"][k]))
    return [scores["moves"][k] for k in order if int(scores["rank"][k]) <= max_retries]


def propose_likelihood(
    agent: Any, frames: torch.Tensor, boards: Sequence[Board] | None, generate: bool = True
) -> dict[str, Any]:
    """:meth:`VideoWorldAgent.propose` for this mover: move ``logits`` [B, 82] (log P(z^1(m))
    for the legal moves, -inf elsewhere), ``first_legal`` [B], the per-board ``scores`` and, with
    ``generate``, the AR's greedy ``next_frame`` and ``codes`` (the report's strip)."""
    from videoworld.evaluate.agent import PASS, move_to_class

    if boards is None:
        raise ValueError("mover 'likelihood' ranks the legal moves: pass the boards too")
    # encoded once for both the scores and the generation (the scores alone encode their own)
    tokens = agent.tokenizer.encode(frames.to(agent.device)) if generate else None
    scores = move_code_scores(agent.ar, agent.ldm, frames, boards, tokens)
    logits = torch.full((len(boards), PASS + 1), float("-inf"))
    for i, s in enumerate(scores):
        for move, lp in zip(s["moves"], s["logprob"].tolist()):
            logits[i, move_to_class(move, boards[i].size)] = lp
    out: dict[str, Any] = {
        "logits": logits,
        "first_legal": torch.tensor([s["first_legal"] for s in scores]),
        "scores": scores,
        "next_frame": None,
        "codes": None,
    }
    if generate:
        gen = agent.ar.generate_move(tokens)
        out["next_frame"], out["codes"] = gen["next_frame"].cpu(), gen["codes"].cpu()
    return out


def decide_likelihood(agent: Any, board: Board, scores: dict[str, Any]) -> tuple[Move, dict]:
    """:meth:`VideoWorldAgent.decide` for this mover, from one board's ``scores``
    (:func:`move_code_scores`): the first candidate (see the module docstring) that is a legal
    stone, or a pass; ``stats`` as the other movers give them."""
    ranked = ranked_candidates(scores, agent.max_retries)
    first_legal = scores["first_legal"]
    stats = {
        "first_try_illegal": not first_legal,
        "first_try_pass": first_legal and ranked[0] is None,
        "retries": 0,
    }
    for i, cand in enumerate(ranked):
        if cand is None and not agent.resample_pass:
            return None, stats
        stats["retries"] = i + (not first_legal)
        move = agent._accept(cand, board)
        if move is not None:
            return move, stats
    return None, stats
