"""LDM inference FLOPs per AR training sample, as a share of the AR model's training FLOPs
(supplement B.1: "LDM increases TFlops by only 3.8%").

Each AR training sample (Go: ``<im_start> x_t <im_end> <act_start> H codes <act_end> <im_start>
x_t+1 <im_end>``) needs the H codes of one clip of 1+H frames, i.e. one LDM inference
(encoder + query former + FSQ; the decoder is not needed). Both sides are counted with
``torch.utils.flop_counter.FlopCounterMode`` on one sample: the LDM's ``codes`` (forward only)
and the AR module's training loss, forward and backward. The analytic ``6 * N * tokens`` of the AR
model (N = non-embedding parameters) is printed beside it.

Run: ``.venv/bin/python benchmarks/ldm_flops.py [--tier default|paper]`` (meta tensors: no real
compute, seconds).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch
from omegaconf import OmegaConf
from torch.utils.flop_counter import FlopCounterMode

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TIERS = {
    "default": ("configs/ldm.yaml", "configs/ar.yaml"),
    "paper": ("configs/paper/ldm.yaml", "configs/paper/ar.yaml"),
}


def count(fn) -> int:
    with FlopCounterMode(display=False) as fc:
        fn()
    return int(fc.get_total_flops())


def ldm_flops(config: str) -> tuple[int, dict]:
    from videoworld.ldm.module import LDMModule

    args = OmegaConf.to_container(OmegaConf.load(ROOT / config).model.init_args, resolve=True)
    with torch.device("meta"):
        module = LDMModule(**{**args, "board_reader": None}).eval()
        s = args["image_size"]
        video = torch.empty(1, 1 + args["H"], 3, s, s)

    def infer() -> None:
        z, _ = module.model.encode(video)
        module.model.fsq(z.float())  # the ids' cost: projection + rounding

    return count(infer), args


def ar_flops(config: str, H: int) -> tuple[int | None, int, int, str]:
    """(counted training FLOPs or None, non-embedding params, tokens per sample, note)."""
    cfg = OmegaConf.load(ROOT / config)
    args = OmegaConf.to_container(cfg.model.init_args, resolve=False)
    layout = args.get("layout", {})
    grid = layout.get("grid", [4, 4])
    tokens = 1 + grid[0] * grid[1] + 1 + 1 + H + 1 + 1 + grid[0] * grid[1] + 1
    try:
        from benchmarks.ar_common import module_from_config, random_batch
    except ImportError as err:  # the AR stage is not there: Llama FLOPs from the config dims
        m = args["model"]
        d, layers = m["d_model"], m["n_layers"]
        hidden = m.get("ffn_hidden") or 64 * -(-8 * d // 3 // 64)
        params = layers * (4 * d * d + 3 * d * hidden)
        return None, params, tokens, f"analytic (videoworld.ar not importable: {err})"
    module, _ = module_from_config(config)
    batch = random_batch(module, 1)
    ids, _ = module.sequence(batch)
    net = getattr(module, "net", None) or module.model
    params = net.num_params()

    def train() -> None:
        module.loss(batch)[0].backward()

    return count(train), params, int(ids.shape[1]), "counted: ARModule.loss forward + backward"


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tier", choices=sorted(TIERS), default="default")
    a = p.parse_args(argv)
    ldm_cfg, ar_cfg = TIERS[a.tier]
    ldm, args = ldm_flops(ldm_cfg)
    H = args["H"]
    counted, params, tokens, note = ar_flops(ar_cfg, H)
    analytic = 6 * params * tokens
    ar = counted if counted is not None else analytic
    print(f"tier {a.tier}: {ldm_cfg} vs {ar_cfg}")
    print(
        f"LDM inference per clip (1+H = {1 + H} frames of {args['image_size']} px): {ldm / 1e9:.4f} GFLOPs"
    )
    print(
        f"AR training per sample ({tokens} tokens, {params / 1e6:.2f}M non-embedding params): "
        f"{ar / 1e9:.4f} GFLOPs [{note}]; analytic 6*N*tokens = {analytic / 1e9:.4f} GFLOPs"
    )
    print(
        f"LDM share: {100 * ldm / ar:.2f}% of the AR training FLOPs "
        f"({100 * ldm / (ar + ldm):.2f}% of the total); paper: +3.8%"
    )


if __name__ == "__main__":
    main()
