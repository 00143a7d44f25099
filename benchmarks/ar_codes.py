"""Go AR diagnostic: teacher-forced accuracy per code step h (z^1 is the move) on val and train
batches, how cleanly the LDM's first code names the move in the train shards (``--purity``), and
what copying x_t as x_{t+1} scores on the val tokens (``--copy``: the baseline of the next frame),
and the AR's distribution over z^1 read as a policy on val clips (``--policy``: top-1 / top-5,
how often its most likely code is a pass code against how often the clip's code is one, the
mean probability on pass codes, the median rank of the clip's code). A pass code is a z^1 whose
most common move in the train shards is a pass.

    .venv/bin/python -m benchmarks.ar_codes --ckpt runs/go/ar/checkpoints/best.ckpt --batches 8
    .venv/bin/python -m benchmarks.ar_codes --copy
    .venv/bin/python -m benchmarks.ar_codes --ckpt runs/go/ar/checkpoints/best.ckpt --policy

The move labels (``meta.json``) are read here, by a diagnostic, never by the AR stage.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
import torch
import webdataset as wds

from benchmarks.ar_common import load_trained
from videoworld.ar.data import ARData
from videoworld.ar.module import ARModule
from videoworld.ar.vocab import CODE
from videoworld.data.shards import decode_member, first_members, list_shards


@torch.no_grad()
def per_step_accuracy(module: ARModule, loader, batches: int) -> tuple[list[float], int]:
    """Teacher-forced accuracy of each code step over the first ``batches`` batches (the module's
    own ``acc_code_h{h}`` logs, weighted by batch size)."""
    right, n = torch.zeros(module.cfg.H), 0
    for i, batch in enumerate(loader):
        if i >= batches:
            break
        _, logs = module.loss(batch)
        bs = batch["tokens"].shape[0]
        right += bs * torch.stack([logs[f"acc_code_h{h + 1}"] for h in range(module.cfg.H)])
        n += bs
    return (right / max(n, 1)).tolist(), n


def copy_baseline(tokens_dir: Path) -> dict[str, float]:
    """Copying x_t's tokens as x_{t+1} on every clip of a token split: the share of the next
    frame's tokens that are right, and of clips whose whole next frame is right."""
    clips = first_members(tokens_dir, "tokens.npy", make_target="make tokenizer")
    same = [clip[0] == clip[1] for clip in clips]
    return {
        "clips": len(same),
        "token_accuracy": float(np.mean([s.mean() for s in same])),
        "exact_frames": float(np.mean([s.all() for s in same])),
    }


def moves_by_code(data_dir: Path) -> tuple[dict[int, Counter], dict[str, Counter]]:
    """The train clips' moves per z^1 id, and z^1 ids per move (a pass is ``"pass"``)."""
    codes, moves = {}, {}
    for kind, member in (("codes", "codes.npy"), ("frames", "meta.json")):
        for shard in list_shards(data_dir / kind / "train"):
            for s in wds.WebDataset(str(shard), shardshuffle=False):
                if kind == "codes":
                    codes[s["__key__"]] = int(decode_member(member, s[member])[0])
                else:
                    moves[s["__key__"]] = str(json.loads(s[member])["moves"][0])
    by_code, by_move = defaultdict(Counter), defaultdict(Counter)
    for k in codes.keys() & moves.keys():
        by_move[moves[k]][codes[k]] += 1
        by_code[codes[k]][moves[k]] += 1
    return by_code, by_move


def code_purity(data_dir: Path) -> dict[str, float]:
    """Share of train clips whose z^1 is its move's most common code, and whose move is its
    code's most common move."""
    by_code, by_move = moves_by_code(data_dir)
    clips = sum(sum(c.values()) for c in by_code.values())

    def top_share(table: dict) -> float:
        return sum(c.most_common(1)[0][1] for c in table.values()) / max(clips, 1)

    return {
        "clips": clips,
        "code_given_move": top_share(by_move),
        "move_given_code": top_share(by_code),
    }


@torch.no_grad()
def z1_policy(module: ARModule, loader, batches: int, pass_codes: list[int]) -> dict[str, float]:
    """The AR's teacher-forced distribution over z^1 (given x_t) on the first ``batches``
    batches, read as a policy over move codes."""
    lo, hi = module.vocab.range(CODE)
    pos = module.target_pos[CODE][0]  # the target after x_t's <act_start>: z^1
    passes = torch.tensor(pass_codes, dtype=torch.long)
    n, sums, ranks = 0, Counter(), []
    for i, batch in enumerate(loader):
        if i >= batches:
            break
        ids, words = module.sequence(batch)
        hidden = module.net(ids[:, :-1], words=words)
        logp = torch.log_softmax(module.net.logits(hidden[:, pos], lo, hi).float(), -1)
        tgt = ids[:, 1:][:, pos] - lo
        n += len(tgt)
        sums["top1"] += int((logp.argmax(-1) == tgt).sum())
        sums["top5"] += int((logp.topk(5).indices == tgt[:, None]).any(-1).sum())
        sums["argmax_pass"] += int(torch.isin(logp.argmax(-1), passes).sum())
        sums["clip_pass"] += int(torch.isin(tgt, passes).sum())
        sums["pass_mass"] += float(logp.exp()[:, passes].sum())
        ranks += (logp > logp.gather(1, tgt[:, None])).sum(-1).tolist()
    out = {k: v / max(n, 1) for k, v in sums.items()}
    return out | {"clips": n, "median_rank": float(np.median(ranks)) if ranks else float("nan")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ckpt", type=Path, default=None, help="a trained Go AR checkpoint")
    parser.add_argument("--data", type=Path, default=Path("data/go"))
    parser.add_argument("--batches", type=int, default=8, help="batches of 64 per split")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--purity", action="store_true", help="also read the train shards' codes")
    parser.add_argument("--copy", action="store_true", help="the copy-x_t baseline on val tokens")
    parser.add_argument("--policy", action="store_true", help="z^1 as a policy on val (--ckpt)")
    args = parser.parse_args()
    if args.policy and args.ckpt is None:
        parser.error("--policy reads an AR: give --ckpt (e.g. runs/go/ar/checkpoints/best.ckpt)")
    if args.copy:
        print(json.dumps({"copy_baseline_val": copy_baseline(args.data / "tokens" / "val")}))
    if args.ckpt is not None:
        module = load_trained(args.ckpt, "make ar", args.threads)
        data = ARData(data_dir=args.data, batch_size=64, num_workers=0, ldm="codes")
        data.setup("fit")
        for split, loader in (("val", data.val_dataloader()), ("train", data.train_dataloader())):
            acc, n = per_step_accuracy(module, loader, args.batches)
            steps = " / ".join(f"{100 * a:.1f}" for a in acc)
            print(
                f"{split}: teacher-forced code accuracy per step h=1..{len(acc)} (%): "
                f"{steps} ({n} clips)"
            )
        if args.policy:
            by_code, _ = moves_by_code(args.data)
            passes = [c for c, moves in by_code.items() if moves.most_common(1)[0][0] == "pass"]
            policy = z1_policy(module, data.val_dataloader(), args.batches, passes)
            print(json.dumps({"z1_policy_val": policy, "pass_codes": sorted(passes)}))
    if args.purity:
        print(json.dumps(code_purity(args.data)))
    if not (args.copy or args.ckpt or args.purity):
        parser.error("nothing to do: give --ckpt, --purity and/or --copy")


if __name__ == "__main__":
    main()
