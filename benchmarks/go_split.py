"""Whose moves find GNU Go's best move, split by what VideoWorld's first proposal is (issue 8).

The eval scores the move each agent plays (:meth:`VideoWorldAgent.decide`: after a pass or an
illegal first proposal, its next candidates). Where VideoWorld's AR draws a stone, the agent
plays what the IDM reads off it; where it draws none (a pass first) it plays the pooled
ranking's next point (with 1000-step ARs the video-only AR drew none, so its agent always did).
This splits the test positions by VideoWorld's first proposal (a stone; a pass where the
best move is a stone; a pass where it is a pass) and prints each agent's chosen-move
Best-Action hits in each part. Then, over VideoWorld's first-proposal
passes, how many have a pooled P(pass) above each of a few thresholds, where the best move is a
pass and where it is a stone: whether a rule that kept confident passes would tell a game's end
from the middle of one. On the eval config's checkpoints (``$VW_RUNS``)::

    .venv/bin/python -m benchmarks.go_split --threads 2
"""

from __future__ import annotations

import argparse
from collections import Counter

import torch

from videoworld.evaluate.agent import PASS, class_to_move
from videoworld.evaluate.go_data import GoEvalData
from videoworld.evaluate.go_metrics import board_of
from videoworld.evaluate.go_module import GoEvalModule
from videoworld.evaluate.players import to_vertex

#: the P(pass) thresholds of the second table
THRESHOLDS = (0.5, 0.9, 0.99)


def part_of(first, best: str) -> str:
    if first is not None:
        return "a stone"
    return "a pass, best move a pass" if best == "PASS" else "a pass, best move a stone"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", default="configs/eval.yaml")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--positions", type=int, default=None, help="default: the whole split")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    from omegaconf import OmegaConf

    cfg = OmegaConf.to_container(OmegaConf.load(args.config), resolve=True)
    module = GoEvalModule(**cfg["model"]["init_args"])
    module.setup("test")
    if "videoworld" not in module.agents:
        raise SystemExit(f"{args.config} builds no VideoWorld agent: set its ar_ckpt")
    data = GoEvalData(**dict(cfg["data"]["init_args"], max_positions=args.positions))
    data.setup("test")
    counts: Counter = Counter()
    for batch in data.positions_loader():
        boards = [board_of(m) for m in batch["meta"]]
        frames = batch["frames"][:, 0]
        outs = {name: agent.propose(frames, boards=boards) for name, agent in module.agents.items()}
        for i, (board, meta) in enumerate(zip(boards, batch["meta"])):
            best = meta["oracle"]["best"].upper()
            first = class_to_move(int(outs["videoworld"]["logits"][i].argmax()), board.size)
            part = part_of(first, best)
            counts[(part, None)] += 1
            p_pass = float(outs["videoworld"]["logits"][i, PASS].exp())  # log-probs, pooled
            for tau in THRESHOLDS:
                counts[(part, tau)] += first is None and p_pass > tau
            for name, agent in module.agents.items():
                move, _ = agent.decide(board, outs[name], i, frames[i : i + 1])
                counts[(part, name)] += to_vertex(move).upper() == best
    print("| VideoWorld's first proposal | positions | " + " | ".join(module.agents) + " |")
    print("|---|---|" + "---|" * len(module.agents))
    for part in ("a stone", "a pass, best move a stone", "a pass, best move a pass"):
        n = counts[(part, None)]
        cells = [
            f"{counts[(part, a)]} ({100 * counts[(part, a)] / max(n, 1):.1f}%)"
            for a in module.agents
        ]
        print(f"| {part} | {n} | " + " | ".join(cells) + " |")
    ends, mids = "a pass, best move a pass", "a pass, best move a stone"
    print(
        f"\n| P(pass) above | best move a pass ({counts[(ends, None)]}) | best move a stone "
        f"({counts[(mids, None)]}) |"
    )
    print("|---|---|---|")
    for tau in THRESHOLDS:
        print(f"| {tau} | {counts[(ends, tau)]} | {counts[(mids, tau)]} |")


if __name__ == "__main__":
    main()
