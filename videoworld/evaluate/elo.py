"""Elo ratings by maximum likelihood over a set of games (paper Table 1's Elo column).

The model is Bradley-Terry on the Elo scale: P(a beats b) = 1 / (1 + 10^((r_b - r_a) / 400)); a
draw counts half a win for each side. One player is the anchor (the paper fixes KataGo-human-9d at
2700; we fix GNU Go level 10, see :data:`DEFAULT_ANCHOR`). A perfect record has no finite maximum
likelihood estimate, so a weak Gaussian prior (``prior_sd`` Elo around the anchor) keeps every
estimate finite; with a few dozen games per pair it moves ratings by a few points only. The 95%
intervals come from the inverse of the observed information (the Hessian of the negative log
posterior) at the estimate.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

SCALE = 400.0 / math.log(10.0)
#: the anchor of our table: GNU Go 3.8 level 10 on 9x9, a documented, reproducible opponent.
DEFAULT_ANCHOR = ("gnugo-l10", 1800.0)


@dataclass(frozen=True)
class Rating:
    name: str
    elo: float
    lo: float
    hi: float
    games: int

    @property
    def half_width(self) -> float:
        return (self.hi - self.lo) / 2


def fit_elo(
    games: Iterable[tuple[str, str, float]],
    anchor: str = DEFAULT_ANCHOR[0],
    anchor_elo: float = DEFAULT_ANCHOR[1],
    prior_sd: float = 800.0,
    iterations: int = 100,
) -> dict[str, Rating]:
    """Ratings from ``(player_a, player_b, score_of_a)`` triples (score 1 win, 0.5 draw, 0 loss).

    Returns a :class:`Rating` per player, the anchor fixed at ``anchor_elo`` (its interval has
    zero width). Raises ``ValueError`` when the anchor played no game.
    """
    games = list(games)
    names = sorted({p for a, b, _ in games for p in (a, b)})
    if anchor not in names:
        raise ValueError(f"anchor {anchor!r} played no game (players: {names})")
    free = [n for n in names if n != anchor]
    index = {n: i for i, n in enumerate(free)}
    a_idx = np.array([index.get(a, -1) for a, _, _ in games])
    b_idx = np.array([index.get(b, -1) for _, b, _ in games])
    score = np.array([s for _, _, s in games], dtype=np.float64)
    if np.any((score < 0) | (score > 1)):
        raise ValueError("scores must lie in [0, 1] (1 win, 0.5 draw, 0 loss)")
    k = len(free)
    theta = np.zeros(k)  # ratings relative to the anchor, in natural-log units
    prior_prec = (SCALE / prior_sd) ** 2

    def pieces(t: np.ndarray):
        ra = np.where(a_idx >= 0, t[a_idx.clip(0)], 0.0)
        rb = np.where(b_idx >= 0, t[b_idx.clip(0)], 0.0)
        p = 1.0 / (1.0 + np.exp(rb - ra))
        grad = np.zeros(k)
        hess = np.zeros((k, k))
        resid = score - p
        w = p * (1 - p)
        for idx, sign in ((a_idx, 1.0), (b_idx, -1.0)):
            m = idx >= 0
            np.add.at(grad, idx[m], sign * resid[m])
        for i_arr, j_arr, sign in (
            (a_idx, a_idx, 1),
            (b_idx, b_idx, 1),
            (a_idx, b_idx, -1),
            (b_idx, a_idx, -1),
        ):
            m = (i_arr >= 0) & (j_arr >= 0)
            np.add.at(hess, (i_arr[m], j_arr[m]), sign * w[m])
        grad -= prior_prec * t
        hess += prior_prec * np.eye(k)
        return grad, hess  # gradient of log posterior, information matrix

    for _ in range(iterations):
        grad, info = pieces(theta)
        step = np.linalg.solve(info, grad)
        theta = theta + np.clip(step, -2.0, 2.0)
        if np.max(np.abs(step)) < 1e-10:
            break
    _, info = pieces(theta)
    sd = np.sqrt(np.diag(np.linalg.inv(info))) if k else np.zeros(0)
    counts = {n: 0 for n in names}
    for a, b, _ in games:
        counts[a] += 1
        counts[b] += 1
    out = {anchor: Rating(anchor, anchor_elo, anchor_elo, anchor_elo, counts[anchor])}
    for n, i in index.items():
        elo = anchor_elo + SCALE * theta[i]
        half = 1.96 * SCALE * sd[i]
        out[n] = Rating(n, float(elo), float(elo - half), float(elo + half), counts[n])
    return out


def expected_score(elo_a: float, elo_b: float) -> float:
    """P(a beats b) under the Elo model."""
    return 1.0 / (1.0 + 10 ** ((elo_b - elo_a) / 400.0))
