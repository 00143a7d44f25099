"""The Go agent's move choice (paper Sec. 5.1): greedy first, sampled retries, and when it passes.

The AR and IDM are replaced by scripted proposals here so that every branch is reached on a real
:class:`Board`; the trained chain plays real games in ``test_pipeline.py``."""

from __future__ import annotations

import pytest
import torch

from videoworld.evaluate.agent import PASS, VideoWorldAgent, move_to_class, symmetry_classes
from videoworld.go.board import Board


class ScriptedAgent(VideoWorldAgent):
    """The agent's choice logic over a fixed list of proposals (first greedy, then the retries)."""

    def __init__(
        self, proposals: list, max_retries: int, resample_pass: bool, eye_guard: bool = False
    ) -> None:
        self.proposals, self.calls = [move_to_class(m) for m in proposals], []
        self.max_retries, self.retry_temperature, self.retry_top_k = max_retries, 1.0, 0
        self.resample_pass, self.branch, self.eye_guard = resample_pass, 0, eye_guard
        self.symmetries, self.mover = 1, "idm"

    def render(self, board: Board) -> torch.Tensor:
        return torch.zeros(1, 3, 8, 8, dtype=torch.uint8)

    def propose(self, frames, temperature=0.0, top_k=0):
        n = frames.shape[0]
        self.calls.append((n, temperature))
        start = 0 if len(self.calls) == 1 else 1
        logits = torch.zeros(n, PASS + 1)
        for i, cls in enumerate(self.proposals[start : start + n]):
            logits[i, cls] = 1.0
        return {"logits": logits}


def board_with_stone() -> Board:
    board = Board(9)
    board.play((4, 4))  # Black at the centre: White to move, (4, 4) is occupied
    return board


def test_legal_first_proposal_is_played_without_retries():
    agent = ScriptedAgent([(2, 2)], max_retries=4, resample_pass=True)
    move, stats = agent.choose(board_with_stone())
    assert move == (2, 2) and stats["retries"] == 0 and not stats["first_try_illegal"]
    assert agent.calls == [(1, 0.0)]


def test_illegal_first_proposal_is_counted_and_retried():
    agent = ScriptedAgent([(4, 4), (4, 4), (3, 3)], max_retries=4, resample_pass=True)
    move, stats = agent.choose(board_with_stone())
    assert move == (3, 3) and stats["first_try_illegal"] and stats["retries"] == 2
    assert agent.calls == [(1, 0.0), (4, 1.0)]  # one batch of sampled candidates


def test_pass_is_resampled_unless_disabled():
    board = board_with_stone()
    agent = ScriptedAgent([None, None, (0, 0)], max_retries=4, resample_pass=True)
    move, stats = agent.choose(board)
    assert move == (0, 0) and stats["first_try_pass"] and not stats["first_try_illegal"]
    accepting = ScriptedAgent([None, (0, 0)], max_retries=4, resample_pass=False)
    move, stats = accepting.choose(board)
    assert move is None and stats["retries"] == 0 and accepting.calls == [(1, 0.0)]
    # without resampling, a sampled pass also ends the search
    accepting = ScriptedAgent([(4, 4), None, (0, 0)], max_retries=4, resample_pass=False)
    assert accepting.choose(board)[0] is None


def test_passes_when_no_candidate_is_a_legal_stone():
    agent = ScriptedAgent([(4, 4), None, (4, 4)], max_retries=2, resample_pass=True)
    move, stats = agent.choose(board_with_stone())
    assert move is None and stats["first_try_illegal"] and stats["retries"] == 2


@pytest.mark.parametrize("branch, symmetries", [(4, 1), (0, 8)])
def test_pooled_retries_are_the_next_most_likely_moves_without_sampling(branch, symmetries):
    """With ``branch`` or ``symmetries`` the candidates after an illegal first move are the
    pooled distribution's next most likely moves (a pass among them is skipped), and nothing is
    sampled."""
    agent = ScriptedAgent([], max_retries=3, resample_pass=True)
    agent.branch, agent.symmetries = branch, symmetries
    ranked = [(4, 4), None, (3, 3), (0, 0)]

    def propose(frames, temperature=0.0, top_k=0):
        agent.calls.append((frames.shape[0], temperature))
        logits = torch.full((1, PASS + 1), -10.0)
        for rank, move in enumerate(ranked):
            logits[0, move_to_class(move)] = -float(rank)
        return {"logits": logits}

    agent.propose = propose
    move, stats = agent.choose(board_with_stone())
    assert move == (3, 3) and stats["first_try_illegal"] and stats["retries"] == 2
    assert agent.calls == [(1, 0.0)]


def test_decide_on_a_batch_row_plays_what_choose_plays():
    """The offline metrics score :meth:`decide` on the batch's proposal: a pooled first pass is
    resampled to the next legal stone, as :meth:`choose` does in a game; sampled retries need the
    position's frame and say so."""
    agent = ScriptedAgent([], max_retries=3, resample_pass=True)
    agent.symmetries = 8
    logits = torch.full((2, PASS + 1), -10.0)
    for row, ranked in enumerate([[None, (4, 4), (3, 3)], [(2, 2), None]]):
        for rank, move in enumerate(ranked):
            logits[row, move_to_class(move)] = -float(rank)
    out = {"logits": logits}
    agent.propose = lambda frames, temperature=0.0, top_k=0: {"logits": logits[:1]}
    board = board_with_stone()
    move, stats = agent.decide(board, out, 0)
    assert move == (3, 3) and stats["first_try_pass"] and stats["retries"] == 2
    assert agent.choose(board)[0] == (3, 3)
    assert agent.decide(board, out, 1)[0] == (2, 2)
    sampled = ScriptedAgent([], max_retries=3, resample_pass=True)
    with pytest.raises(ValueError, match="pass frame"):
        sampled.decide(board, out, 0)


def board_with_eye() -> Board:
    """Black to move, with a single-point eye of its own at the corner (0, 0)."""
    board = Board(9)
    for move in [(0, 1), (8, 8), (1, 0), (8, 7)]:
        board.play(move)
    return board


def test_eye_guard_refuses_filling_an_own_eye_without_calling_it_illegal():
    board = board_with_eye()
    assert board.to_move == "b" and board.is_legal((0, 0))
    plain = ScriptedAgent([(0, 0)], max_retries=2, resample_pass=True)
    assert plain.choose(board)[0] == (0, 0)  # off by default: the legal eye fill is played
    guarded = ScriptedAgent(
        [(0, 0), (0, 0), (2, 2)], max_retries=2, resample_pass=True, eye_guard=True
    )
    move, stats = guarded.choose(board)
    assert move == (2, 2) and stats["retries"] == 2
    assert not stats["first_try_illegal"]  # the legal rate counts only illegal proposals
    # a point beside its stones that is not an eye is played
    assert ScriptedAgent([(0, 2)], 2, True, eye_guard=True).choose(board)[0] == (0, 2)


def test_symmetries_map_each_copys_moves_back_to_the_played_board():
    """``symmetries`` 8 on real rendered frames, with a proposal rule that is not symmetric
    ("the point right of the one stone", read off each turned frame): mapped back to the board
    as played, the 8 copies name the stone's 4 neighbours twice each. A copy mapped the wrong
    way round would land off them."""
    from videoworld.go.render import get_renderer, read_board

    agent = VideoWorldAgent.__new__(VideoWorldAgent)
    agent.symmetries, agent.mover = 8, "idm"
    agent._sym_perm = torch.stack([symmetry_classes(k) for k in range(8)])

    def right_of_stone(frames, temperature=0.0, top_k=0):
        logits = torch.full((frames.shape[0], PASS + 1), -1e9)
        for i, frame in enumerate(frames):
            stones = (read_board(frame.permute(1, 2, 0).numpy()).grid != 0).nonzero()
            ((r, c),) = zip(*stones)
            logits[i, move_to_class((int(r), int(c) + 1))] = 0.0
        return {"logits": logits, "next_frame": frames.float() / 255, "codes": None}

    agent._propose = right_of_stone
    board = Board(9)
    board.play((2, 5))
    img = get_renderer(64, 9).render(board.grid)
    frames = torch.from_numpy(img).permute(2, 0, 1)[None].contiguous()
    out = agent.propose(frames)
    probs = out["logits"].exp()[0]
    neighbours = [move_to_class(m) for m in [(1, 5), (3, 5), (2, 4), (2, 6)]]
    torch.testing.assert_close(probs[neighbours], torch.full((4,), 0.25))
    assert float(probs.sum()) == pytest.approx(1.0, abs=1e-6)
    assert torch.equal(out["next_frame"], frames.float() / 255)  # the unturned copy's frame
    with pytest.raises(ValueError, match="symmetries must be 1"):
        VideoWorldAgent(None, symmetries=9)
