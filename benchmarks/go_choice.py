"""How the Go agent turns the AR's output into a move (issue 8: legal rate, wins against random).

Two measurements on the main job's checkpoints (``configs/eval.yaml``'s paths, ``$VW_RUNS``):

``offline``: for each agent setting (``mover[:branch[:symmetries]]``, e.g. ``idm``, ``idm:0``,
``reader:0``, ``idm:8:8``, ``likelihood``)
the eval's offline metrics (:class:`~videoworld.evaluate.go_metrics.MoveScores`) on the first
``--positions`` test positions, and where its illegal first proposals come from: the point is
occupied (by the opponent's last stone, or another), or it is a ko / suicide, and what the pixel
reader reads off the same generated frame (a legal new stone, no change, an illegal one,
unreadable). That tells the AR's mistakes (no legal stone drawn) from the IDM's (a legal stone
drawn, read as an occupied point)::

    .venv/bin/python -m benchmarks.go_choice offline --positions 256 --agents idm idm:0 reader:0

``random``: games of VideoWorld against the random-legal player, colours alternating, with
agent settings given as JSON (the arena's player spec), e.g. the eye guard::

    .venv/bin/python -m benchmarks.go_choice random --games 20 \\
        --agent '{"max_retries": 81, "eye_guard": true}'
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from pathlib import Path

import torch


def offline(positions: int, agents: list[str], threads: int, data_dir: Path) -> None:
    from videoworld.evaluate.agent import VideoWorldPlayer, class_to_move
    from videoworld.evaluate.go_data import GoEvalData
    from videoworld.evaluate.go_metrics import MoveScores, board_of
    from videoworld.idm.reader import UNREADABLE, reader_moves

    torch.set_num_threads(threads)
    built = {}
    for spec in agents:
        mover, _, rest = spec.partition(":")
        branch, _, symmetries = rest.partition(":")
        player = VideoWorldPlayer(
            mover=mover,
            branch=int(branch) if branch else None,
            symmetries=int(symmetries) if symmetries else None,
            threads=threads,
        )
        built[spec] = player.agent
    scores = {s: MoveScores() for s in agents}
    causes = {s: Counter() for s in agents}
    seconds = Counter()
    data = GoEvalData(data_dir=data_dir, batch_size=32, max_positions=positions)
    data.setup("test")
    loader = data.test_dataloader()
    loader = loader[0] if isinstance(loader, (list, tuple)) else loader
    seen = 0
    for batch in loader:
        frames = batch["frames"]
        boards = [board_of(m) for m in batch["meta"]]
        played = [
            "unknown" if c == UNREADABLE else class_to_move(c, b.size)
            for b, c in zip(boards, reader_moves(frames[:, 0], frames[:, 1]).tolist())
        ]
        for spec, agent in built.items():
            start = time.perf_counter()
            out = agent.propose(frames[:, 0], boards=boards)
            seconds[spec] += time.perf_counter() - start
            drawn = reader_moves(frames[:, 0], (out["next_frame"].clamp(0, 1) * 255).round().byte())
            first_legal = out.get("first_legal")  # the likelihood mover's first-try legality
            for i, (board, meta) in enumerate(zip(boards, batch["meta"])):
                move = class_to_move(int(out["logits"][i].argmax()), board.size)
                legal = None if first_legal is None else bool(first_legal[i])
                chosen, _ = agent.decide(board, out, i, frames[i : i + 1, 0])
                scores[spec].add(board, move, meta["oracle"], played[i], legal=legal, chosen=chosen)
                if legal is False:
                    causes[spec]["the most likely code is no legal move's"] += 1
                    continue
                if move is None or board.is_legal(move):
                    continue
                cause = "occupied" if board.grid[move] != 0 else "ko or suicide"
                if move == board.last_point:
                    cause = "occupied by the opponent's last stone"
                read = int(drawn[i])
                if read == UNREADABLE:
                    frame = "unreadable"
                elif class_to_move(read, board.size) is None:
                    frame = "no change"
                else:
                    legal = board.is_legal(class_to_move(read, board.size))
                    frame = "a legal stone" if legal else "an illegal stone"
                causes[spec][f"{cause}, the frame shows {frame}"] += 1
        seen += len(boards)
        if seen >= positions:
            break
    for spec in agents:
        vals = {k: round(float(v), 2) for k, v in scores[spec].as_dict().items()}
        per = 1e3 * seconds[spec] / max(scores[spec].n, 1)
        print(f"{spec}: {vals}, {per:.0f} ms a position (batches of 32)")
        for cause, n in sorted(causes[spec].items(), key=lambda kv: -kv[1]):
            print(f"  illegal first proposals, {cause}: {n}")


def against_random(games: int, agent: dict, workers: int) -> None:
    from videoworld.evaluate.arena import run_arena, schedule, summarise

    me = {"kind": "videoworld", "name": "videoworld", **agent}
    jobs = schedule(me, [{"kind": "random", "seed": 0, "name": "random"}], games, referee=None)
    start = time.perf_counter()
    results = run_arena(jobs, workers=workers, progress=False)
    summary = summarise(results)
    pair = summary["pairs"]["videoworld vs random"]
    legal = summary["legal_first_try_pct"]["videoworld"]
    print(
        f"agent {json.dumps(agent)}: {pair['wins']:g} of {pair['games']} wins against random, "
        f"legal first try {legal:.1f}%, {time.perf_counter() - start:.0f} s"
    )
    for r in results:
        passes = sum(m == "pass" for m in r.moves)
        print(f"  {r.black} (B) - {r.white} (W): {r.result}, {len(r.moves)} plies, {passes} passes")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="what", required=True)
    off = sub.add_parser("offline", help="offline metrics and the causes of illegal proposals")
    off.add_argument("--positions", type=int, default=256)
    off.add_argument("--agents", nargs="+", default=["idm", "idm:0", "reader:0"])
    off.add_argument("--threads", type=int, default=2)
    off.add_argument("--data", type=Path, default=Path("data/go"))
    rnd = sub.add_parser("random", help="games of VideoWorld against the random-legal player")
    rnd.add_argument("--games", type=int, default=10)
    rnd.add_argument("--agent", type=json.loads, default={}, help="player spec overrides (JSON)")
    rnd.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    if args.what == "offline":
        offline(args.positions, args.agents, args.threads, args.data)
    else:
        against_random(args.games, args.agent, args.workers)


if __name__ == "__main__":
    main()
