"""How the Go agent pools its symmetry copies (``symmetries: 8``), and what its illegal first
proposals are, on the test positions (paper Sec. 5.1's offline metrics).

For each test position both agents of the eval config turn the board into its symmetries, as
the eval does; each copy's move probabilities (:meth:`VideoWorldAgent.symmetry_copies`) are
pooled three ways: ``mean`` of the probabilities (the agent's rule), ``geo`` (mean of the
log-probabilities) and ``vote`` (each copy's first move, ties broken by the mean). Prints legal
first try, Best-Action Acc (also on stones), Action-Value and pass share per agent and rule,
the claim (VideoWorld minus video-only) per rule, and, for VideoWorld's ``mean``, every illegal
first proposal: the point, whose stone is there and how many plies ago it was played, the three
most likely moves. Every figure here is of the first proposals (no retries: the eval's
``best_action_first_pct``). Run after ``make all`` (``configs/eval.yaml``'s checkpoints,
``$VW_RUNS``)::

    .venv/bin/python -m benchmarks.go_pooling --threads 2
"""

from __future__ import annotations

import argparse

import torch
import torch.nn.functional as F

from videoworld.evaluate.agent import PASS, class_to_move
from videoworld.evaluate.go_data import GoEvalData
from videoworld.evaluate.go_metrics import MoveScores, board_of, paired_difference
from videoworld.evaluate.go_module import GoEvalModule
from videoworld.evaluate.players import from_vertex

RULES = ("mean", "geo", "vote")


def pool(copies: torch.Tensor) -> dict[str, torch.Tensor]:
    """Copies' probabilities [n, B, M] -> each rule's scores [B, M] (argmax = the move)."""
    mean = copies.mean(0)
    votes = F.one_hot(copies.argmax(-1), copies.shape[-1]).float().sum(0)
    return {
        "mean": mean,
        "geo": copies.clamp_min(1e-12).log().mean(0),
        "vote": votes + 1e-3 * mean,  # the mean only breaks ties between equal votes
    }


def illegal_row(board, meta: dict, move, probs: torch.Tensor) -> str:
    top = probs.topk(3)
    ranked = ", ".join(
        f"{class_to_move(int(c))} {float(p):.3f}" for p, c in zip(top.values, top.indices)
    )
    where = f"  game {meta['game_id']} ply {meta['ply']}: {move}"
    if int(board.grid[move]) == 0:
        where += " on an empty point (ko or suicide)"
    else:
        history = [from_vertex(v, board.size) for v in meta["history"]]
        ago = len(history) - 1 - max(i for i, h in enumerate(history) if h == move)
        own = int(board.grid[move]) == (1 if board.to_move == "b" else 2)
        where += f" on {'its own' if own else 'an opponent'} stone played {ago} plies before"
    return f"{where}; top 3: {ranked}; pass {float(probs[PASS]):.3f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", default="configs/eval.yaml")
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    from omegaconf import OmegaConf

    cfg = OmegaConf.to_container(OmegaConf.load(args.config), resolve=True)
    module = GoEvalModule(**cfg["model"]["init_args"])
    module.setup("test")
    data = GoEvalData(**cfg["data"]["init_args"])
    data.setup("test")
    scores = {(a, r): MoveScores() for a in module.agents for r in RULES}
    illegal = []
    for batch in data.positions_loader():
        boards = [board_of(m) for m in batch["meta"]]
        for name, agent in module.agents.items():
            pooled = pool(agent.symmetry_copies(batch["frames"][:, 0])[0])
            for rule, score in pooled.items():
                for i, (board, meta) in enumerate(zip(boards, batch["meta"])):
                    move = class_to_move(int(score[i].argmax()), board.size)
                    scores[(name, rule)].add(board, move, meta["oracle"], key=batch["__key__"][i])
                    bad = move is not None and not board.is_legal(move)
                    if bad and name == "videoworld" and rule == "mean":
                        illegal.append(illegal_row(board, meta, move, score[i]))
    for (name, rule), s in scores.items():
        d = s.as_dict()
        print(
            f"{name:10s} {rule:4s} legal {d['legal_pct']:.1f}  best {d['best_action_acc_pct']:.1f}"
            f"  stones {d['best_action_stone_pct']:.1f}  AV {d['action_value_pct']:.1f}"
            f"  pass {d['pass_pct']:.1f}  ({d['positions']} positions)"
        )
    if {"videoworld", "video-only"} <= set(module.agents):
        for rule in RULES:
            c = paired_difference(
                scores[("videoworld", rule)].hits, scores[("video-only", rule)].hits
            )
            print(
                f"claim {rule:4s} {c['diff_pct']:+.1f} [{c['lo_pct']:+.1f}, {c['hi_pct']:+.1f}]"
                f"  (only VideoWorld {c['a_only']}, only video-only {c['b_only']})"
            )
    print(f"VideoWorld's illegal first proposals (mean): {len(illegal)}")
    print("\n".join(illegal))


if __name__ == "__main__":
    main()
