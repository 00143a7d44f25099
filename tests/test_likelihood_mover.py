"""The ``likelihood`` mover (:mod:`videoworld.evaluate.likelihood`): the frames after each legal
move, and the choice among the legal moves given their move codes' ranks. The move codes come
from scripted scores here, so that every branch is reached on a real :class:`Board`; the smoke
chain's real AR and LDM score them in ``test_pipeline.py``."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from videoworld.evaluate import likelihood
from videoworld.evaluate.agent import as_black
from videoworld.evaluate.go_metrics import MoveScores
from videoworld.go.board import Board
from videoworld.go.render import get_renderer


def board_with_capture() -> Board:
    """White to move; White at (0, 1) captures the Black stone at (0, 0)."""
    board = Board(9)
    for move in [(0, 0), (1, 0), (8, 8)]:
        board.play(move)
    return board


def test_after_frames_show_each_legal_move_with_its_captures_as_the_agent_sees_it():
    board = board_with_capture()
    assert board.to_move == "w"
    moves, frames = likelihood.after_frames(board, 64)
    assert moves == board.legal_moves(include_pass=True) and moves[-1] is None
    assert frames.shape == (len(moves), 3, 64, 64) and frames.dtype == torch.uint8
    render = get_renderer(64, 9).render
    after = board.copy()
    after.play((0, 1))
    assert after.grid[0, 0] == 0  # the capture happened
    k = moves.index((0, 1))
    expected = render(as_black(after.grid, "w"))  # White, the mover, drawn as Black
    assert np.array_equal(frames[k].permute(1, 2, 0).numpy(), expected)
    # the pass shows the board unchanged, in the mover's colours
    assert np.array_equal(frames[-1].permute(1, 2, 0).numpy(), render(as_black(board.grid, "w")))
    board.play(None)
    board.play(None)
    with pytest.raises(ValueError, match="game is over"):
        likelihood.after_frames(board, 64)


def scores_for(board: Board, ranks: dict) -> dict:
    """Scripted scores: the ``ranks`` given (move -> code rank), every other legal move ranked
    beyond them; log-probabilities decrease with the rank."""
    moves = board.legal_moves(include_pass=True)
    rank = [ranks.get(m, 1000 + i) for i, m in enumerate(moves)]
    return {
        "moves": moves,
        "codes": torch.arange(len(moves)),
        "logprob": -torch.tensor(rank, dtype=torch.float),
        "rank": torch.tensor(rank),
        "first_legal": min(rank) == 0,
    }


def test_candidates_follow_the_code_ranks_within_max_retries():
    board = board_with_capture()
    s = scores_for(board, {(4, 4): 3, (0, 1): 1, None: 2})
    assert likelihood.ranked_candidates(s, max_retries=3) == [(0, 1), None, (4, 4)]
    assert likelihood.ranked_candidates(s, max_retries=1) == [(0, 1)]
    assert likelihood.ranked_candidates(s, max_retries=0) == []
    tied = dict(s, logprob=torch.zeros(len(s["moves"])), rank=torch.zeros(len(s["moves"])))
    assert likelihood.ranked_candidates(tied, 0) == s["moves"]  # ties keep board order


class Agent:
    """What :func:`decide_likelihood` reads of an agent (the AR and LDM are scripted away)."""

    ar = ldm = tokenizer = device = None

    def __init__(self, max_retries: int, resample_pass: bool = True) -> None:
        self.max_retries, self.resample_pass = max_retries, resample_pass

    def _accept(self, move, board):
        return move if move is not None and board.is_legal(move) else None


@pytest.mark.parametrize(
    "ranks, max_retries, resample_pass, move, illegal, retries",
    [
        ({(0, 1): 0}, 8, True, (0, 1), False, 0),  # the top code is a legal move's
        ({(0, 1): 2}, 8, True, (0, 1), True, 1),  # two codes of no legal move before it
        ({None: 0, (2, 2): 1}, 8, True, (2, 2), False, 1),  # a pass code is skipped
        ({None: 0, (2, 2): 1}, 8, False, None, False, 0),  # or accepted
        ({(2, 2): 9}, 8, True, None, True, 0),  # beyond max_retries: pass
    ],
)
def test_decide_takes_the_first_legal_stone_in_code_order(
    ranks, max_retries, resample_pass, move, illegal, retries
):
    board = board_with_capture()
    agent = Agent(max_retries, resample_pass)
    chosen, stats = likelihood.decide_likelihood(agent, board, scores_for(board, ranks))
    assert chosen == move and stats["first_try_illegal"] == illegal
    if chosen is not None:
        assert stats["retries"] == retries


def test_a_first_proposal_of_no_legal_move_scores_as_illegal_whatever_move_is_given():
    board = board_with_capture()
    oracle = {"best": "B1", "top_moves": [["B1", 10.0]]}  # (0, 1) in GTP coordinates
    scores = MoveScores()
    scores.add(board, (0, 1), oracle, legal=False)
    scores.add(board, (0, 1), oracle)
    vals = scores.as_dict()
    assert vals["legal_pct"] == 50.0 and vals["best_action_acc_pct"] == 50.0
    assert vals["action_value_pct"] == 50.0 and vals["pass_pct"] == 0.0
