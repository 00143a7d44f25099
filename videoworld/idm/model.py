"""The Inverse Dynamics Model (IDM) of VideoWorld, supplement A ("Inverse dynamics model").

A ResNet-18 reads the predicted next frame x_{t+1} (optionally stacked with the current frame x_t
as extra input channels) and is globally average pooled to one (1, 512) feature. A shared MLP
maps each of the H latent codes of the LDM (FSQ code *vectors*, not ids) to (H, 512). The
(H + 1, 512) rows go through one more MLP to the output size and are average pooled over the
rows to the action: 7 control values for the robot, 82 move logits (81 points + pass) for 9x9 Go.

Plain ``nn.Module`` file: no Lightning import. The ResNet-18 is written here because torchvision
does not import beside the CPU torch wheel; its trunk (no classifier) has the standard
11,176,512 parameters for 3 input channels (He et al., 2016, Table 1, 18-layer column).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from einops import rearrange, reduce
from torch import nn

#: ResNet-18: (output channels, blocks, first stride) of its four stages.
RESNET18_STAGES: tuple[tuple[int, int, int], ...] = (
    (64, 2, 1),
    (128, 2, 2),
    (256, 2, 2),
    (512, 2, 2),
)
STEM_CHANNELS = 64
STEM_KERNEL = 7


class BasicBlock(nn.Module):
    """Two 3x3 conv-BN layers with an identity (or 1x1 projection) shortcut."""

    def __init__(self, c_in: int, c_out: int, stride: int = 1) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(c_in, c_out, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(c_out)
        self.conv2 = nn.Conv2d(c_out, c_out, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(c_out)
        self.act = nn.ReLU(inplace=True)
        self.shortcut: nn.Module = nn.Identity()
        if stride != 1 or c_in != c_out:
            self.shortcut = nn.Sequential(
                nn.Conv2d(c_in, c_out, 1, stride, bias=False), nn.BatchNorm2d(c_out)
            )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.act(self.bn1(self.conv1(x)))
        y = self.bn2(self.conv2(y))
        return self.act(y + self.shortcut(x))


class ResNet18Trunk(nn.Module):
    """ResNet-18 without its classifier: [B, C, S, S] -> globally average pooled [B, 512].

    The stem is the standard 7x7 stride-2 conv + 3x3 stride-2 max pool, so the last feature map
    is S/32 on a side (S = 32 gives 1x1, which still works).
    """

    def __init__(
        self, in_channels: int = 3, stages: Sequence[tuple[int, int, int]] = RESNET18_STAGES
    ) -> None:
        super().__init__()
        self.stem = nn.Sequential(
            nn.Conv2d(in_channels, STEM_CHANNELS, STEM_KERNEL, 2, STEM_KERNEL // 2, bias=False),
            nn.BatchNorm2d(STEM_CHANNELS),
            nn.ReLU(inplace=True),
            nn.MaxPool2d(3, 2, 1),
        )
        layers: list[nn.Module] = []
        c_in = STEM_CHANNELS
        for c_out, blocks, stride in stages:
            for b in range(blocks):
                layers.append(BasicBlock(c_in, c_out, stride if b == 0 else 1))
                c_in = c_out
        self.layers = nn.Sequential(*layers)
        self.out_channels = c_in
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
        for m in self.modules():  # zero-init the last BN of each block: starts as identity
            if isinstance(m, BasicBlock):
                nn.init.zeros_(m.bn2.weight)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return reduce(self.layers(self.stem(x)), "b c h w -> b c", "mean")


def mlp(d_in: int, d_hidden: int, d_out: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(d_in, d_hidden), nn.GELU(), nn.Linear(d_hidden, d_out))


class InverseDynamicsModel(nn.Module):
    """Frame + H latent codes -> action (supplement A).

    Args:
        in_channels: 3 for the next frame alone, 6 with the current frame stacked before it.
        code_dim: length of one FSQ code vector (``len(levels)``, 6 for [8,8,8,5,5,5]).
        out_dim: 7 (robot) or board_size**2 + 1 (Go).
        width: the shared row width (512, the ResNet-18 feature size).
        hidden: hidden width of the code MLP and of the output MLP.
        coord_channels: append two maps of the pixel's row and column in [-1, 1] to the input
            (CoordConv, Liu et al. 2018). Not in the paper: after global average pooling a
            plain CNN struggles to say *where* a change is, which a Go move is all about.
    """

    def __init__(
        self,
        in_channels: int = 3,
        code_dim: int = 6,
        out_dim: int = 82,
        width: int = 512,
        hidden: int = 512,
        coord_channels: bool = False,
        state_dim: int = 0,
    ) -> None:
        super().__init__()
        self.coord_channels = coord_channels
        self.trunk = ResNet18Trunk(in_channels + (2 if coord_channels else 0))
        self.frame_proj: nn.Module = (
            nn.Identity()
            if self.trunk.out_channels == width
            else nn.Linear(self.trunk.out_channels, width)
        )
        self.code_mlp = mlp(code_dim, hidden, width)
        self.state_mlp = mlp(state_dim, hidden, width) if state_dim else None
        self.head = mlp(width, hidden, out_dim)

    def forward(
        self, frames: torch.Tensor, codes: torch.Tensor, state: torch.Tensor | None = None
    ) -> torch.Tensor:
        """frames: float [B, C, S, S]; codes: FSQ code vectors [B, H, D]; ``state`` [B,
        state_dim] (with ``state_dim``: one more row, the robot's own state) -> [B, out_dim]."""
        if self.coord_channels:
            frames = torch.cat([frames, coordinate_maps(frames)], dim=1)
        frame_row = rearrange(self.frame_proj(self.trunk(frames)), "b c -> b 1 c")
        rows = [frame_row, self.code_mlp(codes)]  # [B, 1 + H (+ 1), width]
        if self.state_mlp is not None:
            if state is None:
                raise ValueError("this IDM reads the robot state (state_dim > 0): pass state")
            rows.append(rearrange(self.state_mlp(state), "b c -> b 1 c"))
        return reduce(self.head(torch.cat(rows, dim=1)), "b n o -> b o", "mean")


def coordinate_maps(x: torch.Tensor) -> torch.Tensor:
    """[B, C, S, S] -> [B, 2, S, S]: row and column coordinates in [-1, 1]."""
    b, _, h, w = x.shape
    rows = torch.linspace(-1, 1, h, device=x.device, dtype=x.dtype)
    cols = torch.linspace(-1, 1, w, device=x.device, dtype=x.dtype)
    grid = torch.stack(torch.meshgrid(rows, cols, indexing="ij"))
    return grid.expand(b, -1, -1, -1)


def fsq_code_table(levels: Sequence[int]) -> torch.Tensor:
    """Every FSQ code vector, in id order: [prod(levels), len(levels)] floats in [-1, 1].

    The implicit FSQ codebook (Mentzer et al., 2023): id -> mixed-radix digits (first level least
    significant), digit d of level L -> (d - L // 2) / (L // 2). This is the convention of
    ``vector_quantize_pytorch.FSQ.indices_to_codes`` (checked in the tests).
    """
    lv = torch.tensor(list(levels), dtype=torch.long)
    basis = torch.cumprod(torch.cat([torch.ones(1, dtype=torch.long), lv[:-1]]), 0)
    ids = torch.arange(int(lv.prod()), dtype=torch.long)
    digits = (rearrange(ids, "k -> k 1") // basis) % lv
    half = (lv // 2).float()
    return (digits.float() - half) / half
