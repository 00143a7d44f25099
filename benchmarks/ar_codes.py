"""Go AR diagnostic: teacher-forced accuracy per code step h (z^1 is the move) on val and train
batches, and how cleanly the LDM's first code names the move in the train shards.

    .venv/bin/python -m benchmarks.ar_codes --ckpt runs/go/ar/checkpoints/best.ckpt --batches 8

The move labels (``meta.json``) are read here, by a diagnostic, never by the AR stage.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter, defaultdict
from pathlib import Path

import torch
import webdataset as wds

from benchmarks.ar_common import load_trained
from videoworld.ar.data import ARData
from videoworld.ar.module import ARModule
from videoworld.ar.vocab import CODE
from videoworld.data.shards import decode_member, list_shards


@torch.no_grad()
def per_step_accuracy(module: ARModule, loader, batches: int) -> tuple[list[float], int]:
    """Teacher-forced accuracy of each code step over the first ``batches`` batches."""
    right, n = torch.zeros(module.cfg.H), 0
    lo, hi = module.vocab.range(CODE)
    pos = module.target_pos[CODE]
    for i, batch in enumerate(loader):
        if i >= batches:
            break
        ids, _ = module.sequence(batch)
        hidden = module.net(ids[:, :-1])
        pred = module.net.logits(hidden[:, pos], lo, hi).argmax(-1)
        right += (pred == ids[:, 1:][:, pos] - lo).float().sum(0)
        n += ids.shape[0]
    return (right / max(n, 1)).tolist(), n


def code_purity(data_dir: Path) -> dict[str, float]:
    """Share of train clips whose z^1 is its move's most common code, and whose move is its
    code's most common move."""
    codes, moves = {}, {}
    for kind, member in (("codes", "codes.npy"), ("frames", "meta.json")):
        for shard in list_shards(data_dir / kind / "train"):
            for s in wds.WebDataset(str(shard), shardshuffle=False):
                if kind == "codes":
                    codes[s["__key__"]] = int(decode_member(member, s[member])[0])
                else:
                    moves[s["__key__"]] = json.loads(s[member])["moves"][0]
    keys = [k for k in codes if k in moves]
    by_move, by_code = defaultdict(Counter), defaultdict(Counter)
    for k in keys:
        by_move[moves[k]][codes[k]] += 1
        by_code[codes[k]][moves[k]] += 1

    def top_share(table: dict) -> float:
        return sum(c.most_common(1)[0][1] for c in table.values()) / max(len(keys), 1)

    return {
        "clips": len(keys),
        "code_given_move": top_share(by_move),
        "move_given_code": top_share(by_code),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ckpt", type=Path, required=True)
    parser.add_argument("--data", type=Path, default=Path("data/go"))
    parser.add_argument("--batches", type=int, default=8, help="batches of 64 per split")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--purity", action="store_true", help="also read the train shards' codes")
    args = parser.parse_args()
    module = load_trained(args.ckpt, "make ar", args.threads)
    data = ARData(data_dir=args.data, batch_size=64, num_workers=0, ldm="codes")
    data.setup("fit")
    for split, loader in (("val", data.val_dataloader()), ("train", data.train_dataloader())):
        acc, n = per_step_accuracy(module, loader, args.batches)
        steps = " / ".join(f"{100 * a:.1f}" for a in acc)
        print(
            f"{split}: teacher-forced code accuracy per step h=1..{len(acc)} (%): {steps} ({n} clips)"
        )
    if args.purity:
        print(json.dumps(code_purity(args.data)))


if __name__ == "__main__":
    main()
