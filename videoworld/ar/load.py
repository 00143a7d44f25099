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


def make_target(stage: str, domain: str = "go") -> str:
    """The make command that writes ``stage``'s checkpoint for ``domain`` (Go is the default)."""
    return f"make {stage}" + ("" if domain == "go" else f" DOMAIN={domain}")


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
    stage: str = "ar",
    domain: str = "go",
    tokenizer_ckpt: str | Path | None = None,
    hint: str = "",
) -> Any:
    """The AR checkpoint ``path`` in eval mode on the CPU, its frozen tokenizer replaced by
    ``tokenizer_ckpt`` when given. A missing file's error names the make target that writes it:
    ``stage`` (``ar``, ``ar_video_only``, ``ar_oracle``) or the tokenizer, for ``domain``."""
    from videoworld.ar.module import ARModule

    path = require_ckpt(path, make_target(stage, domain), "AR", hint)
    override = {}
    if tokenizer_ckpt:  # an init argument of the AR
        target = make_target("tokenizer", domain)
        override["tokenizer_ckpt"] = str(require_ckpt(tokenizer_ckpt, target, "tokenizer"))
    return ARModule.load_from_checkpoint(path, map_location="cpu", **override).eval()
