"""Loading the frozen upstream tokenizer that decodes generated frame tokens into images."""

from __future__ import annotations

import importlib
from pathlib import Path

import torch

DEFAULT_TOKENIZER_CLASS = "videoworld.tokenizer.module.TokenizerModule"


def load_frozen_tokenizer(path: Path | str, layout=None):
    """``<TokenizerModule>.load_from_checkpoint(path)``, in eval mode with gradients off.

    The class is the one the checkpoint names (``_class_path``, written by the CLI), else
    :data:`DEFAULT_TOKENIZER_CLASS`. When ``layout`` (a :class:`~videoworld.ar.config.LayoutConfig`)
    is given, the tokenizer's ``codebook_size`` and ``grid`` must match it.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(
            f"tokenizer checkpoint {path} not found: run 'make tokenizer' first"
        )
    ckpt = torch.load(path, map_location="cpu", weights_only=False, mmap=True)
    class_path = (ckpt.get("hyper_parameters") or {}).get("_class_path", DEFAULT_TOKENIZER_CLASS)
    del ckpt
    module_name, name = class_path.rsplit(".", 1)
    cls = getattr(importlib.import_module(module_name), name)
    tok = cls.load_from_checkpoint(path, map_location="cpu", weights_only=False)
    tok.eval().requires_grad_(False)
    if layout is not None:
        size = getattr(tok, "codebook_size", None)
        if size is not None and int(size) != layout.frame_vocab:
            raise ValueError(
                f"tokenizer {path} has codebook_size {int(size)} but layout.frame_vocab is "
                f"{layout.frame_vocab}: set model.init_args.layout.frame_vocab: {int(size)}"
            )
        grid = getattr(tok, "grid", None)
        if grid is not None and tuple(int(g) for g in grid) != tuple(layout.grid):
            raise ValueError(
                f"tokenizer {path} has grid {tuple(grid)} but layout.grid is {tuple(layout.grid)}: "
                f"set model.init_args.layout.grid: {list(grid)}"
            )
    return tok
