"""Move latency of the VideoWorld Go engine against GNU Go level 10's time per move (issue 8).

Both engines answer ``genmove`` on the same test positions (the first ``--positions`` of
``data/go/frames/test``, rebuilt from their ``meta.json`` history). VideoWorld's time is one
``VideoWorldPlayer.genmove``: it renders, tokenizes, generates and runs the IDM, and retries
illegal proposals. GNU Go's time is one GTP ``genmove`` after the history was replayed with
``play``. Prints p50 / p95 in milliseconds. Run after ``make all``::

    .venv/bin/python -m benchmarks.go_latency --positions 40 --threads 2 [--branch 8] [--no-gnugo]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from sgfmill import common

from benchmarks.ar_generate import percentile
from videoworld.data.shards import first_members
from videoworld.evaluate.agent import VideoWorldPlayer
from videoworld.evaluate.go_metrics import board_of
from videoworld.evaluate.players import GTPPlayer


def gnugo_times(metas: list[dict]) -> list[float]:
    """GNU Go level 10's ``genmove`` time (ms) on each position, its history replayed first."""
    gnugo = GTPPlayer(level=10)
    theirs = []
    try:
        for meta in metas:
            gnugo.reset(9, meta.get("komi", 7.5))
            colour = "b"
            for vertex in meta["history"]:
                gnugo.observe(colour, common.move_from_vertex(vertex.lower(), 9))
                colour = "w" if colour == "b" else "b"
            t0 = time.perf_counter()
            gnugo.engine.genmove(meta["to_move"])
            theirs.append((time.perf_counter() - t0) * 1e3)
    finally:
        gnugo.close()
    return theirs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--positions", type=int, default=40)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--config", default="configs/eval.yaml")
    parser.add_argument("--data", type=Path, default=Path("data/go/frames/test"))
    parser.add_argument("--branch", type=int, default=None, help="the agent's branch (config's)")
    parser.add_argument("--no-gnugo", action="store_true", help="time VideoWorld only")
    args = parser.parse_args()
    metas = first_members(args.data, "meta.json", args.positions)

    player = VideoWorldPlayer(config=args.config, threads=args.threads, branch=args.branch)
    player.genmove(board_of(metas[0]))  # warm-up (first-call allocations)
    ours = []
    for meta in metas:
        t0 = time.perf_counter()
        player.genmove(board_of(meta))
        ours.append((time.perf_counter() - t0) * 1e3)

    theirs = [] if args.no_gnugo else gnugo_times(metas)
    for name, ms in (("VideoWorld engine", ours), ("GNU Go level 10", theirs)):
        if not ms:
            continue
        print(
            f"{name}: p50 {percentile(ms, 50):.1f} ms, p95 {percentile(ms, 95):.1f} ms per move "
            f"over {len(ms)} test positions ({args.threads} torch threads for VideoWorld)"
        )


if __name__ == "__main__":
    main()
