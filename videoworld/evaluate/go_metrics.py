"""Offline Go metrics against the stored oracle labels (paper Sec. 5.1, Table 1).

- Legal rate: share of first-try proposals that are legal moves.
- Best-Action Acc: share of positions where the chosen move (the one the agent plays, after its
  retries: see :class:`MoveScores`) equals the oracle's best move (GNU Go level 10's
  ``reg_genmove``; the paper's oracle is KataGo-9d). Where the game is over the best move is a
  pass, and an agent that always passes scores on those positions, so Best-Action Acc on stones
  is also given: over the positions whose best move is a stone.
- Action-Value: the oracle's value of the chosen move divided by the value of its best move
  (GNU Go's ``top_moves`` values; 0 when the move is not among them). The paper uses KataGo's
  policy prior instead; where the best move has no positive value (late endgame) the ratio is 1
  for the best move and 0 otherwise.
- Best-Action Acc and Action-Value of the first proposal: the same for the model's most likely
  move before any retry (the figures the reports gave before session 39).
- Game move: share of positions where the first proposal equals the move played in the game
  (read off the true next frame by the pixel reader): issue 7's IDM accuracy given the AR's
  generated frame and codes, the closed-loop counterpart of its accuracy given the true frame.
- Pass: share of first proposals that are a pass (the agent's failure mode when the AR copies
  the board; with ``resample_pass`` the agent then plays its next candidate).

The paper's central claim, reproduced small (Table 1: VideoWorld against the video-only
transformer), is the difference of two agents' Best-Action Acc on the same positions:
:func:`paired_difference` gives it with a 95% interval and McNemar's exact test, both over the
positions where exactly one of the two agents found the best move. The claim is taken on the
chosen moves; the first proposals' difference is given beside it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from videoworld.evaluate.players import to_vertex
from videoworld.evaluate.stats import common_keys
from videoworld.go.board import Board, Move


def board_of(meta: dict) -> Board:
    """The position of a test clip: the moves of ``history`` from the empty board."""
    board = Board(meta.get("board_size", 9), komi=meta.get("komi", 7.5))
    colour = "b"
    from sgfmill import common

    for vertex in meta["history"]:
        board.play(common.move_from_vertex(vertex.lower(), board.size), colour)
        colour = "w" if colour == "b" else "b"
    if board.to_move != meta["to_move"]:
        raise ValueError(
            f"position {meta.get('game_id')}/{meta.get('ply')}: history implies "
            f"{board.to_move} to move, meta says {meta['to_move']}"
        )
    return board


def action_value(move: Move, oracle: dict) -> float:
    top = {v.upper(): float(val) for v, val in oracle.get("top_moves", [])}
    chosen = to_vertex(move).upper()
    best = oracle["best"].upper()
    best_value = top.get(best, max(top.values(), default=0.0))
    if best_value <= 0:
        return 1.0 if chosen == best else 0.0
    return max(0.0, top.get(chosen, 0.0)) / best_value


#: ``MoveScores.add``'s default ``chosen``: the agent plays its first proposal
FIRST = "first"


@dataclass
class MoveScores:
    """Running sums of the offline metrics for one agent.

    Two moves per position: the *first proposal* (the model's most likely move, before any
    retry) gives the legal rate, the pass rate and the game move; the *chosen* move (what the
    agent plays: after an illegal first proposal, or a pass the agent resamples, its next
    candidates) gives Best-Action Acc and Action-Value, as the oracle judges the move an engine
    answers ``genmove`` with. Best-Action Acc of the first proposals is kept beside them."""

    n: int = 0
    legal: int = 0
    best: int = 0
    value: float = 0.0
    first_best: int = 0
    first_value: float = 0.0
    passes: int = 0
    played_n: int = 0
    played: int = 0
    stone_n: int = 0
    stone_best: int = 0
    hits: dict[str, bool] = field(default_factory=dict)  # position key -> chosen move is best
    first_hits: dict[str, bool] = field(default_factory=dict)  # the same for the first proposal

    def add(
        self,
        board: Board,
        move: Move,
        oracle: dict,
        played: Move | str = "unknown",
        key: str | None = None,
        legal: bool | None = None,
        chosen: Move | str = FIRST,
    ) -> None:
        """``move``: the first proposal; ``chosen``: the move played (default: ``move``);
        ``played``: the game's move at this position (``"unknown"`` when it cannot be read);
        ``key``: the position's name for :func:`paired_difference` (default: its index);
        ``legal``: ``False`` when the first proposal named no legal move at all (the likelihood
        mover's most likely code is no legal move's), whatever ``move`` is: it then scores as
        illegal, no best move, value 0; ``None``: ``move``'s own legality."""
        if legal is None:
            legal = move is None or board.is_legal(move)
        best = oracle["best"].upper()
        first_hit = legal and to_vertex(move).upper() == best
        if chosen == FIRST:
            chosen, chosen_legal = move, legal
        else:
            chosen_legal = chosen is None or board.is_legal(chosen)
        hit = chosen_legal and to_vertex(chosen).upper() == best
        key = str(self.n) if key is None else key
        self.hits[key], self.first_hits[key] = hit, first_hit
        self.n += 1
        self.legal += legal
        self.best += hit
        self.first_best += first_hit
        if best != "PASS":
            self.stone_n += 1
            self.stone_best += hit
        self.value += action_value(chosen, oracle) if chosen_legal else 0.0
        self.first_value += action_value(move, oracle) if legal else 0.0
        self.passes += legal and move is None
        if played != "unknown":
            self.played_n += 1
            self.played += legal and move == played

    def as_dict(self) -> dict[str, float]:
        n = max(self.n, 1)
        return {
            "positions": self.n,
            "legal_pct": 100 * self.legal / n,
            "best_action_acc_pct": 100 * self.best / n,
            "stone_positions": self.stone_n,
            "best_action_stone_pct": 100 * self.stone_best / max(self.stone_n, 1),
            "action_value_pct": 100 * self.value / n,
            "best_action_first_pct": 100 * self.first_best / n,
            "action_value_first_pct": 100 * self.first_value / n,
            "pass_pct": 100 * self.passes / n,
            "game_move_positions": self.played_n,
            "game_move_acc_pct": 100 * self.played / max(self.played_n, 1),
        }


def paired_difference(a: dict[str, bool], b: dict[str, bool], z: float = 1.96) -> dict[str, float]:
    """Best-Action Acc of agent ``a`` minus agent ``b`` over the positions both were scored on.

    ``a`` and ``b`` map a position's key to whether the agent found the best move there
    (:attr:`MoveScores.hits`). With ``a_only`` / ``b_only`` the positions where only that agent
    did, the difference is ``(a_only - b_only) / n``. Its interval is the normal approximation
    for paired proportions, ``d +- z * sqrt(((a_only + b_only) / n - d^2) / n)``, and ``p_value``
    is McNemar's exact test: two-sided, ``a_only`` against Binomial(a_only + b_only, 1/2). Both
    cover the test positions only, not the spread of retraining the models.
    """
    keys = common_keys(a, b, "position")
    n = len(keys)
    a_only = sum(a[k] and not b[k] for k in keys)
    b_only = sum(b[k] and not a[k] for k in keys)
    d = (a_only - b_only) / n
    half = z * math.sqrt(max((a_only + b_only) / n - d * d, 0.0) / n)
    m = a_only + b_only
    tail = sum(math.comb(m, i) for i in range(min(a_only, b_only) + 1))
    return {
        "positions": n,
        "diff_pct": 100 * d,
        "lo_pct": 100 * (d - half),
        "hi_pct": 100 * (d + half),
        "a_only": a_only,
        "b_only": b_only,
        "p_value": min(1.0, 2 * tail / 2**m) if m else 1.0,
    }
