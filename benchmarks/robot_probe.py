"""Robot tokenizer probe (issues 4 and 10): can the objects' positions be read off the tokens?

Every agent sees the robot scene through the tokenizer's 8x8 ids, so whatever the ids lose, no
stage can use. This trains a small convolutional regressor, on the frames of the train episodes,
to read the three blocks' table positions (x, y), the drawer's and the switch's joint positions
from (a) the token ids of a tokenizer checkpoint (an embedding per id on the 8x8 grid) or (b) the
64-px pixels themselves (the reference), and prints the RMSE on the val episodes beside the val
spread (a probe that learns nothing scores about the spread). Object states come from the
recorded ``scene_obs``: this is a diagnostic of the representation, not a stage, and no stage
reads them.

    .venv/bin/python -m benchmarks.robot_probe --input tokens --tokenizer runs/robot/tokenizer/checkpoints/best.ckpt
    .venv/bin/python -m benchmarks.robot_probe --input codes --tokenizer runs/robot/tokenizer/checkpoints/best.ckpt
    .venv/bin/python -m benchmarks.robot_probe --input pixels

``--png PATH`` (with ``--input tokens``) also writes six val frames over their reconstructions
from the ids (3x, nearest neighbour), to see what the ids keep.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch
import webdataset as wds
from einops import rearrange
from torch import nn

from data_recipes.robot_samples import untile
from videoworld.data.shards import decode_member, list_shards

# scene_obs indices (videoworld.envs.scene.Scene.scene_obs): block positions, then two joints
TARGETS = {
    "red x": 6, "red y": 7, "blue x": 12, "blue y": 13, "pink x": 18, "pink y": 19,
    "drawer": 1, "switch": 3,
}  # fmt: skip


def episode_frames(split_dir: Path, every: int) -> tuple[np.ndarray, np.ndarray]:
    """Every ``every``-th frame of each recorded episode [N, S, S, 3] and its targets in cm [N, T]."""
    frames, targets = [], []
    for shard in list_shards(split_dir):
        for s in wds.WebDataset(str(shard), shardshuffle=False):
            fr = untile(decode_member("frames.png", s["frames.png"]))
            obs = decode_member("scene_obs.npy", s["scene_obs.npy"])
            frames.append(fr[::every])
            targets.append(obs[: len(fr)][::every][:, list(TARGETS.values())] * 100.0)
    if not frames:
        raise SystemExit(f"no episodes in {split_dir}: run 'make data DOMAIN=robot'")
    return np.concatenate(frames), np.concatenate(targets).astype(np.float32)


class TokenProbe(nn.Module):
    """Id embedding on the token grid -> three 3x3 convolutions -> MLP.

    ``codes`` [vocab, D] (the FSQ implicit codebook) fixes the embedding to each id's quantised
    latent vector, followed by a learned linear map: ids with near code values start near.
    """

    def __init__(
        self, vocab: int, grid: int, n_out: int, width: int = 128, codes: torch.Tensor | None = None
    ) -> None:
        super().__init__()
        if codes is None:
            self.emb: nn.Module = nn.Embedding(vocab, 64)
        else:
            fixed = nn.Embedding.from_pretrained(codes.float(), freeze=True)
            self.emb = nn.Sequential(fixed, nn.Linear(codes.shape[1], 64))
        layers, c = [], 64
        for _ in range(3):
            layers += [nn.Conv2d(c, width, 3, 1, 1), nn.GELU()]
            c = width
        self.conv = nn.Sequential(*layers)
        self.head = nn.Sequential(
            nn.Linear(width * grid * grid, 512), nn.GELU(), nn.Linear(512, n_out)
        )

    def forward(self, ids: torch.Tensor) -> torch.Tensor:
        x = rearrange(self.emb(ids), "b h w c -> b c h w")
        return self.head(self.conv(x).flatten(1))


class PixelProbe(nn.Module):
    """Three stride-2 stages of two 3x3 convolutions (64 -> 8 px) -> MLP."""

    def __init__(self, size: int, n_out: int) -> None:
        super().__init__()
        layers, c = [], 3
        for width in (32, 64, 64):
            layers += [nn.Conv2d(c, width, 3, 2, 1), nn.GELU(), nn.Conv2d(width, width, 3, 1, 1)]
            layers += [nn.GELU()]
            c = width
        self.conv = nn.Sequential(*layers)
        self.head = nn.Sequential(
            nn.Linear(64 * (size // 8) ** 2, 512), nn.GELU(), nn.Linear(512, n_out)
        )

    def forward(self, frames: torch.Tensor) -> torch.Tensor:
        return self.head(self.conv(frames.float() / 127.5 - 1).flatten(1))


def write_strip(path: Path, frames: np.ndarray, tok, ids: torch.Tensor, n: int = 6) -> None:
    """``n`` evenly spaced frames (top row) over the tokenizer's reconstructions (bottom row)."""
    import cv2

    idx = np.linspace(0, len(frames) - 1, n).astype(int)
    rec = (tok.decode(ids[idx]) * 255).round().byte()
    rec = rearrange(rec, "n c h w -> n h w c").numpy()
    img = np.vstack([np.hstack(list(frames[idx])), np.hstack(list(rec))])
    img = cv2.resize(img, (img.shape[1] * 3, img.shape[0] * 3), interpolation=cv2.INTER_NEAREST)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--input",
        choices=("tokens", "codes", "pixels"),
        default="tokens",
        help="tokens: a learned embedding per id; codes: each id's FSQ code vector; pixels",
    )
    p.add_argument(
        "--tokenizer", type=Path, default=Path("runs/robot/tokenizer/checkpoints/best.ckpt")
    )
    p.add_argument("--data", type=Path, default=Path("data/robot"))
    p.add_argument("--steps", type=int, default=1500)
    p.add_argument("--every", type=int, default=4, help="every n-th frame of the train episodes")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--png", type=Path, default=None, help="write val frames over reconstructions")
    args = p.parse_args(argv)
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    ft, yt = episode_frames(args.data / "episodes" / "train", args.every)
    fv, yv = episode_frames(args.data / "episodes" / "val", 2)
    if args.input in ("tokens", "codes"):
        from videoworld.tokenizer.module import TokenizerModule

        if not args.tokenizer.is_file():
            raise SystemExit(f"{args.tokenizer} not found: run 'make tokenizer DOMAIN=robot'")
        tok = TokenizerModule.load_from_checkpoint(args.tokenizer, map_location="cpu").eval()

        def encode(f: np.ndarray) -> torch.Tensor:
            x = rearrange(torch.from_numpy(f), "n h w c -> n c h w")
            return torch.cat([tok.encode(x[i : i + 512]) for i in range(0, len(x), 512)])

        xt, xv = encode(ft), encode(fv)
        if args.png is not None:
            write_strip(args.png, fv, tok, xv)
        codes = None
        if args.input == "codes":  # [vocab, D]: every id through the FSQ implicit codebook
            every = torch.arange(tok.codebook_size).view(-1, 1, 1)
            codes = rearrange(tok.net.ids_to_latents(every), "v d 1 1 -> v d")
        net: nn.Module = TokenProbe(tok.codebook_size, tok.cfg.grid, len(TARGETS), codes=codes)
    else:
        xt, xv = (rearrange(torch.from_numpy(f), "n h w c -> n c h w") for f in (ft, fv))
        net = PixelProbe(ft.shape[1], len(TARGETS))
    yt, yv = torch.from_numpy(yt), torch.from_numpy(yv)
    mu, sd = yt.mean(0), yt.std(0)
    opt = torch.optim.AdamW(net.parameters(), 1e-3, weight_decay=0.01)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, 1e-3, total_steps=args.steps, pct_start=0.05)
    t0 = time.time()
    for _ in range(args.steps):
        i = torch.randint(0, len(xt), (128,))
        loss = ((net(xt[i]) - (yt[i] - mu) / sd) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
    with torch.no_grad():
        pred = torch.cat([net(xv[j : j + 256]) for j in range(0, len(xv), 256)]) * sd + mu
    rmse = ((pred - yv) ** 2).mean(0).sqrt()
    spread = yv.std(0)
    print(
        f"{args.input} probe, {args.steps} steps on {len(xt)} train frames ({time.time() - t0:.0f} s); "
        f"{len(xv)} val frames, RMSE (val spread) in cm:"
    )
    print(
        "  "
        + ", ".join(
            f"{k} {r:.1f} ({s:.1f})" for k, r, s in zip(TARGETS, rmse.tolist(), spread.tolist())
        )
    )
    return {k: float(r) for k, r in zip(TARGETS, rmse.tolist())}


if __name__ == "__main__":
    main()
