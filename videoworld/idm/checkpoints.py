"""The IDM's upstream checkpoints (supplement A): the LDM's code table, and an IDM to start from.

Plain functions, no Lightning module of their own: :class:`videoworld.idm.module.IDMModule` calls
them in ``setup("fit")``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from einops import rearrange


def ldm_code_table(path: Path) -> tuple[torch.Tensor, list[int]]:
    """The LDM's own id -> code-vector map over its whole codebook, and its FSQ levels."""
    if not path.is_file():
        raise FileNotFoundError(
            f"LDM checkpoint {path} not found: run 'make ldm' first "
            f"(or set model.init_args.ldm_ckpt null to use fsq_levels)"
        )
    from videoworld.ldm.module import LDMModule

    ldm = LDMModule.load_from_checkpoint(path, map_location="cpu").eval()
    ids = rearrange(torch.arange(ldm.num_codes), "k -> k 1")
    with torch.no_grad():
        table = torch.cat([ldm.ids_to_codes(chunk)[:, 0].float() for chunk in ids.split(8192)])
    return table, [int(v) for v in ldm.hparams.levels]


def init_state(path: Path, code_table: torch.Tensor, ldm_ckpt: Any) -> dict[str, torch.Tensor]:
    """The state dict of an IDM fit before (``init_ckpt``), checked to read the same codes."""
    if not path.is_file():
        raise FileNotFoundError(
            f"IDM init_ckpt {path} not found: fit that IDM first (videoworld fit --config "
            "<its config>), or set model.init_args.init_ckpt null to train from scratch"
        )
    theirs = torch.load(path, map_location=code_table.device, weights_only=True)["state_dict"]
    if not torch.equal(theirs["code_table"].to(code_table), code_table):
        raise ValueError(
            f"IDM init_ckpt {path} was fit on another LDM's codes (its code table differs "
            f"from {ldm_ckpt}'s): refit it on this LDM's codes"
        )
    return theirs
