"""LDM ablations on Go clips (issue 5; supplement Alg. 1): train :class:`LatentDynamicsModel` with
some options changed, in memory, and print the evidence figures every ``--every`` steps.

Figures: ``ratio`` = future-frame MSE / copy-frame-0 MSE on the val clips (below 1 beats copying),
``next_board`` = share of val clips whose reconstructed frame 1 reads (``read_board``) as the
true frame 1, ``per_h`` the same for every step h, ``usage`` distinct code ids per step. Only
pixels are read (``frames.png``); no labels.

Run after ``make data``::

    .venv/bin/python benchmarks/ldm_ablation.py --overrides '{"code_map": false}' --steps 1000

``--overrides`` is JSON merged over the model arguments of ``--config`` (default
``configs/ldm.yaml``); ``--no-fsq`` passes the continuous z to the decoder (an upper bound that
shows what the FSQ bottleneck costs); ``--oracle-codes`` replaces z by a learned embedding of the
move that the board reader sees between frames h-1 and h (a diagnostic of the decoder alone:
can it draw a move it is told? It prints the training batch's ratio). One thread by default
(``--threads``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
import yaml
from einops import rearrange

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from videoworld.data.shards import first_members  # noqa: E402
from videoworld.go.render import get_renderer  # noqa: E402
from videoworld.ldm.model import LatentDynamicsModel, change_weighted_mse  # noqa: E402
from videoworld.ldm.module import param_groups  # noqa: E402

MODEL_KEYS = set(LatentDynamicsModel.__init__.__code__.co_varnames[1:])


def load_clips(split_dir: Path, n: int, frames: int) -> torch.Tensor:
    """The first ``n`` clips of a frames split as uint8 ``[n, 1+H, 3, S, S]``."""
    tiled = first_members(split_dir, "frames.png", n)
    return torch.from_numpy(
        np.stack([rearrange(t, "h (t w) c -> t c h w", t=frames) for t in tiled])
    )


def read_moves(u: torch.Tensor, size: int) -> torch.Tensor:
    """Clips uint8 [B, 1+H, 3, S, S] -> [B, H] index of the point that became a stone between
    frames h-1 and h (board reader, pixels only), 81 when none did."""
    reader = get_renderer(size)
    grids = [
        reader.read_many(rearrange(u[:, t], "b c y x -> b y x c").numpy())
        for t in range(u.shape[1])
    ]
    out = torch.full((u.shape[0], u.shape[1] - 1), 81)
    for t in range(1, u.shape[1]):
        new = ((grids[t - 1] == 0) & (grids[t] != 0)).reshape(len(u), -1)
        for i in np.flatnonzero(new.any(1)):
            out[i, t - 1] = int(np.flatnonzero(new[i])[0])
    return out


def to_float(u: torch.Tensor) -> torch.Tensor:
    return u.float() / 127.5 - 1


@torch.no_grad()
def evaluate(model: LatentDynamicsModel, val: torch.Tensor, H: int, size: int) -> dict:
    reader = get_renderer(size)
    model.eval()
    mse, base, ids_all, ok = [], [], [], np.zeros(H)
    for i in range(0, len(val), 50):
        u = val[i : i + 50]
        x = to_float(u)
        rec, _, ids = model(x)
        mse.append(F.mse_loss(rec[:, 1:], x[:, 1:]).item())
        base.append(F.mse_loss(x[:, :1].expand_as(x[:, 1:]), x[:, 1:]).item())
        rec_u = ((rec.clamp(-1, 1) + 1) * 127.5).round().to(torch.uint8)
        for h in range(1, H + 1):
            pred = reader.read_many(rearrange(rec_u[:, h], "b c y x -> b y x c").numpy())
            true = reader.read_many(rearrange(u[:, h], "b c y x -> b y x c").numpy())
            ok[h - 1] += (pred == true).all(axis=(1, 2)).sum()
        ids_all.append(ids)
    model.train()
    ids = torch.cat(ids_all)
    per_h = (ok / len(val)).round(3).tolist()
    return {
        "ratio": round(float(np.mean(mse) / np.mean(base)), 4),
        "next_board": per_h[0],
        "per_h": per_h,
        "usage": [len(ids[:, h].unique()) for h in range(H)],
    }


@torch.no_grad()
def misses(model: LatentDynamicsModel, val: torch.Tensor, size: int) -> dict:
    """Where the reconstructions go wrong, read point by point: per step h, how the changed
    points read (``"prev>true>pred"`` counts, 0 empty / 1 black / 2 white), and for frame 1 the
    share of clips with a capture and how many of them are right."""
    reader = get_renderer(size)
    model.eval()
    rec = torch.cat([model(to_float(val[i : i + 50]))[0] for i in range(0, len(val), 50)])
    model.train()
    rec_u = ((rec.clamp(-1, 1) + 1) * 127.5).round().to(torch.uint8)

    def grid(t: torch.Tensor) -> np.ndarray:
        return reader.read_many(rearrange(t, "b c y x -> b y x c").numpy())

    out: dict = {"per_step": {}}
    for h in range(1, val.shape[1]):
        prev, true, pred = grid(val[:, h - 1]), grid(val[:, h]), grid(rec_u[:, h])
        changed = prev != true
        keys = [f"{a}>{b}>{c}" for a, b, c in zip(prev[changed], true[changed], pred[changed])]
        out["per_step"][h] = dict(sorted(Counter(keys).items(), key=lambda kv: -kv[1]))
        if h == 1:
            ok = (pred == true).all(axis=(1, 2))
            capture = ((prev != 0) & (true == 0)).any(axis=(1, 2))
            out["frame1_right"] = round(float(ok.mean()), 4)
            out["clips_with_capture"] = round(float(capture.mean()), 4)
            out["right_among_captures"] = (
                round(float(ok[capture].mean()), 4) if capture.any() else None
            )
    return out


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--config", type=Path, default=ROOT / "configs/ldm.yaml")
    p.add_argument("--overrides", default="{}", help="JSON over the model arguments")
    p.add_argument("--data", type=Path, default=ROOT / "data/go/frames")
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--every", type=int, default=250)
    p.add_argument("--lr", type=float, default=None, help="default: the config's")
    p.add_argument("--batch-size", type=int, default=16)
    p.add_argument("--train-clips", type=int, default=6000)
    p.add_argument("--val-clips", type=int, default=400)
    p.add_argument("--no-fsq", action="store_true")
    p.add_argument("--oracle-codes", action="store_true")
    p.add_argument(
        "--no-round",
        action="store_true",
        help="FSQ's projections and tanh bound without the rounding (what the rounding costs)",
    )
    p.add_argument(
        "--misses", action="store_true", help="at the end, print where the reconstructions fail"
    )
    p.add_argument("--ckpt", type=Path, default=None, help="score an LDM checkpoint, no training")
    p.add_argument(
        "--change-weight", type=float, default=None, help="default: the config's change_weight"
    )
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    init = yaml.safe_load(args.config.read_text())["model"]["init_args"]
    init.update(json.loads(args.overrides))
    lr = args.lr or float(init["lr"])
    cw = float(init.get("change_weight", 0.0) if args.change_weight is None else args.change_weight)
    kw = {k: tuple(v) if isinstance(v, list) else v for k, v in init.items() if k in MODEL_KEYS}
    H, size = kw["H"], kw["image_size"]
    train = load_clips(args.data / "train", args.train_clips, 1 + H)
    val = load_clips(args.data / "val", args.val_clips, 1 + H)
    model = LatentDynamicsModel(**kw)
    if args.ckpt:  # the checkpoint's own network; --steps is ignored
        from videoworld.ldm.module import LDMModule

        model = LDMModule.load_from_checkpoint(args.ckpt, map_location="cpu").model
        H, size = model.H, model.image_size
        print(json.dumps({"ckpt": str(args.ckpt)} | evaluate(model, val, H, size)), flush=True)
        print(json.dumps({"misses": misses(model, val, size)}), flush=True)
        return
    if args.no_fsq:
        model.quantize = lambda z: (z, torch.zeros(z.shape[:2], dtype=torch.long))
    if args.no_round:
        fsq = model.fsq

        def unrounded(z: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
            return fsq.project_out(torch.tanh(fsq.project_in(z))), torch.zeros(
                z.shape[:2], dtype=torch.long
            )

        model.quantize = unrounded
    params = list(model.parameters())
    if args.oracle_codes and model.decoder.code_table is not None:
        p.error(
            "--oracle-codes replaces the code ids too: add --overrides '{\"code_table\": false}'"
        )
    if args.oracle_codes:
        moves = torch.nn.Embedding(82, kw["channels"][-1])
        params += list(moves.parameters())
    # the config's code_table_lr_scale, as LDMModule.configure_optimizers
    groups = param_groups(model, params, lr, float(init.get("code_table_lr_scale", 1.0)))
    opt = torch.optim.AdamW(groups, lr=lr, weight_decay=0.01, betas=(0.9, 0.99))

    def schedule(step: int) -> float:  # 100 warm-up steps, then cosine to 5%
        cos = 0.5 * (1 + np.cos(np.pi * min(step, args.steps) / args.steps))
        return min(1.0, (step + 1) / 100) * max(0.05, cos)

    sched = torch.optim.lr_scheduler.LambdaLR(opt, schedule)
    print(
        json.dumps(
            {"model": kw, "lr": lr, "change_weight": cw, "train": len(train), "val": len(val)}
        ),
        flush=True,
    )
    t0 = time.time()
    for step in range(1, args.steps + 1):
        u = train[torch.randint(0, len(train), (args.batch_size,))]
        x = to_float(u)
        if args.oracle_codes:
            f = model.encoder(rearrange(x, "b t c y x -> b c t y x"))
            rec = model.decode(moves(read_moves(u, size)), f[:, :, 0], x[:, 0])
        else:
            rec = model(x)[0]
        loss = change_weighted_mse(rec, x, cw)
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
        opt.step()
        sched.step()
        if step % args.every == 0 or step == args.steps:
            out = {"step": step, "seconds": round(time.time() - t0)}
            if args.oracle_codes:  # the model's own codes mean nothing here: the batch's ratio
                copy = F.mse_loss(x[:, :1].expand_as(x[:, 1:]), x[:, 1:])
                out["train_ratio"] = round(float(F.mse_loss(rec[:, 1:], x[:, 1:]) / copy), 4)
            else:
                out |= evaluate(model, val, H, size)
            print(json.dumps(out), flush=True)

    if args.misses:
        print(json.dumps({"misses": misses(model, val, size)}), flush=True)


if __name__ == "__main__":
    main()
