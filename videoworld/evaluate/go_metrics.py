"""Offline Go metrics against the stored oracle labels (paper Sec. 5.1, Table 1).

- Legal rate: share of first-try proposals that are legal moves.
- Best-Action Acc: share of positions where the move equals the oracle's best move (GNU Go
  level 10's ``reg_genmove``; the paper's oracle is KataGo-9d).
- Game move: share of positions where the move equals the one played in the game (read off the
  true next frame by the pixel reader): issue 7's IDM accuracy given the AR's generated frame
  and codes, the closed-loop counterpart of the IDM's accuracy given the true next frame.
- Pass: share of proposals that are a pass (the agent's failure mode when the AR copies the
  board).
- Action-Value: the oracle's value of the chosen move divided by the value of its best move
  (GNU Go's ``top_moves`` values; 0 when the move is not among them). The paper uses KataGo's
  policy prior instead; where the best move has no positive value (late endgame) the ratio is 1
  for the best move and 0 otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

from videoworld.evaluate.players import to_vertex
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


@dataclass
class MoveScores:
    """Running sums of the three offline metrics for one agent."""

    n: int = 0
    legal: int = 0
    best: int = 0
    value: float = 0.0
    passes: int = 0
    played_n: int = 0
    played: int = 0

    def add(self, board: Board, move: Move, oracle: dict, played: Move | str = "unknown") -> None:
        """``played``: the game's move at this position (``"unknown"`` when it cannot be read)."""
        self.n += 1
        self.legal += move is None or board.is_legal(move)
        self.best += to_vertex(move).upper() == oracle["best"].upper()
        self.value += action_value(move, oracle)
        self.passes += move is None
        if played != "unknown":
            self.played_n += 1
            self.played += move == played

    def as_dict(self) -> dict[str, float]:
        n = max(self.n, 1)
        return {
            "positions": self.n,
            "legal_pct": 100 * self.legal / n,
            "best_action_acc_pct": 100 * self.best / n,
            "action_value_pct": 100 * self.value / n,
            "pass_pct": 100 * self.passes / n,
            "game_move_positions": self.played_n,
            "game_move_acc_pct": 100 * self.played / max(self.played_n, 1),
        }
