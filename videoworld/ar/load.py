"""Loading a trained AR checkpoint for the stages after it (paper Sec. 3.3): the IDM's generated
inputs (supplement A) and the closed-loop agents (Sec. 5).

One function for both, so that every caller names the tokenizer the same way: an AR fitted
before session 24 keeps the tokenizer path its config gave, often relative (``runs/go/...``),
which then resolves against the current directory and may load another run's tokenizer without
a word. ``tokenizer_ckpt`` replaces it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any


def require_ckpt(path: str | Path, target: str, what: str, hint: str = "") -> Path:
    """``path`` as a Path if it is a file, else FileNotFoundError naming the make ``target`` that
    writes it (and ``hint``, another way out, in brackets)."""
    path = Path(path)
    if not path.is_file():
        extra = f" ({hint})" if hint else ""
        raise FileNotFoundError(f"{what} checkpoint {path} not found: run '{target}' first{extra}")
    return path


def load_ar(
    path: str | Path,
    target: str = "make ar",
    tokenizer_ckpt: str | Path | None = None,
    hint: str = "",
) -> Any:
    """The AR checkpoint ``path`` (``target``: the make target that writes it) in eval mode on
    the CPU, its frozen tokenizer replaced by ``tokenizer_ckpt`` when given (the tokenizer's make
    target is ``target``'s with ``tokenizer`` for the stage, so ``DOMAIN=robot`` carries over)."""
    from videoworld.ar.module import ARModule

    path = require_ckpt(path, target, "AR", hint)
    override = {}
    if tokenizer_ckpt:  # an init argument of the AR
        tok_target = " ".join(["make", "tokenizer", *target.split()[2:]])
        override["tokenizer_ckpt"] = str(require_ckpt(tokenizer_ckpt, tok_target, "tokenizer"))
    return ARModule.load_from_checkpoint(path, map_location="cpu", **override).eval()
