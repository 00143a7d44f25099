"""Speed of the Go agent's guess check (``videoworld.ar.generate.DRAFT_BLOCK``) on a trained AR.

Each test board is turned into its 8 symmetries, as the eval's agent does (``symmetries: 8``), and
``generate_move`` decodes the 8 rows greedily with x_t's tokens checked as the guess, once per
block size and round (the rounds interleave the sizes, so the machine's drift spreads over all).
Prints milliseconds a move per round and whether every size gave the ids of the first. Run after
``make all`` (``configs/eval.yaml``'s checkpoints, ``$VW_RUNS``)::

    .venv/bin/python -m benchmarks.go_draft_block --boards 24 --rounds 4 --blocks 1000 16 8 4
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch
from einops import rearrange

import videoworld.ar.generate as generate_module
from videoworld.data.shards import first_members
from videoworld.evaluate.agent import VideoWorldPlayer
from videoworld.evaluate.go_metrics import board_of
from videoworld.go.augment import NUM_SYMMETRIES, symmetry_frames


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", default="configs/eval.yaml")
    parser.add_argument("--data", type=Path, default=Path("data/go/frames/test"))
    parser.add_argument("--boards", type=int, default=24)
    parser.add_argument("--rounds", type=int, default=4)
    parser.add_argument("--blocks", type=int, nargs="+", default=[1000, 16, 8, 4])
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    agent = VideoWorldPlayer(config=args.config, threads=args.threads).agent
    tokens = []
    for meta in first_members(args.data, "meta.json", args.boards, "make data"):
        hwc = rearrange(agent.render(board_of(meta)), "b c y x -> b y x c").numpy()
        turned = np.stack([symmetry_frames(hwc, k) for k in range(NUM_SYMMETRIES)])
        frames = torch.from_numpy(rearrange(turned, "n b y x c -> (n b) c y x")).contiguous()
        tokens.append(agent.tokenizer.encode(frames))
    default = generate_module.DRAFT_BLOCK
    times: dict[int, list[float]] = {b: [] for b in args.blocks}
    ids: dict[int, torch.Tensor] = {}
    try:
        for _ in range(args.rounds):
            for block in args.blocks:
                generate_module.DRAFT_BLOCK = block
                start = time.perf_counter()
                out = [agent.ar.generate_move(t, decode=False, speculative=True) for t in tokens]
                times[block].append((time.perf_counter() - start) / len(tokens) * 1e3)
                ids.setdefault(
                    block,
                    torch.cat(
                        [torch.cat([o["codes"], o["next_tokens"].flatten(1)], 1) for o in out]
                    ),
                )
    finally:
        generate_module.DRAFT_BLOCK = default
    first = ids[args.blocks[0]]
    print(f"{len(tokens)} boards x {NUM_SYMMETRIES} symmetries, {args.threads} thread(s)")
    for block in args.blocks:
        rounds = " ".join(f"{t:.0f}" for t in times[block])
        print(
            f"block {block}: {rounds} ms a move (min {min(times[block]):.0f}); "
            f"same ids as block {args.blocks[0]}: {torch.equal(ids[block], first)}"
        )


if __name__ == "__main__":
    main()
