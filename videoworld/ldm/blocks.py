"""Convolutional building blocks of the LDM encoder and decoder (supplement Alg. 1, the
``encoder`` and ``decoder`` of time-causal 3D convolutions).

Time-causal means each convolution pads ``kt - 1`` frames of zeros in front of the clip only, and
normalisation is per frame (GroupNorm over channels and space of one frame), so no value of frame
k can depend on a later frame. Tensors are channel-first ``[B, C, T, H, W]``.
"""

from __future__ import annotations

import math

import torch.nn.functional as F
from einops import rearrange
from torch import Tensor, nn


class CausalConv3d(nn.Module):
    """A 3D convolution padded in time with ``dilation * (kt - 1)`` zero frames in front only."""

    def __init__(
        self,
        c_in: int,
        c_out: int,
        kernel: tuple[int, int, int],
        stride: tuple[int, int, int] = (1, 1, 1),
        dilation: int = 1,
    ) -> None:
        super().__init__()
        kt, kh, kw = kernel
        self.time_pad = dilation * (kt - 1)
        self.conv = nn.Conv3d(
            c_in,
            c_out,
            kernel,
            stride=stride,
            dilation=(dilation, 1, 1),
            padding=(0, (kh - 1) // 2, (kw - 1) // 2),
        )

    def forward(self, x: Tensor) -> Tensor:
        return self.conv(F.pad(x, (0, 0, 0, 0, self.time_pad, 0)))


class FrameNorm(nn.Module):
    """GroupNorm applied to each frame on its own (statistics never mix time steps)."""

    def __init__(self, channels: int, groups: int = 8) -> None:
        super().__init__()
        self.norm = nn.GroupNorm(math.gcd(groups, channels), channels)

    def forward(self, x: Tensor) -> Tensor:
        t = x.shape[2]
        y = self.norm(rearrange(x, "b c t h w -> (b t) c h w"))
        return rearrange(y, "(b t) c h w -> b c t h w", t=t)


class ResBlock(nn.Module):
    """Two causal 3D convolutions with per-frame norm and SiLU, plus the identity."""

    def __init__(self, channels: int, kt: int, dilation: int = 1) -> None:
        super().__init__()
        self.body = nn.Sequential(
            FrameNorm(channels),
            nn.SiLU(),
            CausalConv3d(channels, channels, (kt, 3, 3), dilation=dilation),
            FrameNorm(channels),
            nn.SiLU(),
            CausalConv3d(channels, channels, (kt, 3, 3), dilation=dilation),
        )

    def forward(self, x: Tensor) -> Tensor:
        return x + self.body(x)


class Encoder(nn.Module):
    """Causal 3D CNN with down-scale layers (Alg. 1 ``encoder``): frames [B, 3, T, S, S] ->
    features [B, C, T, S / (patch * 2^(L-1)), ...]. The first down-scale is a patch embedding
    (kernel = stride = ``patch`` in space, one frame in time); each further entry of ``channels``
    adds a causal 3D convolution of stride 2 in space; every scale has ``res_blocks`` causal
    residual blocks."""

    def __init__(self, channels: list[int], patch: int, kt: int, res_blocks: int) -> None:
        super().__init__()
        layers: list[nn.Module] = [
            CausalConv3d(3, channels[0], (1, patch, patch), stride=(1, patch, patch))
        ]
        layers += [ResBlock(channels[0], kt) for _ in range(res_blocks)]
        for c_in, c_out in zip(channels[:-1], channels[1:]):
            layers += [
                FrameNorm(c_in),
                nn.SiLU(),
                CausalConv3d(c_in, c_out, (kt, 4, 4), stride=(1, 2, 2)),
            ]
            layers += [ResBlock(c_out, kt) for _ in range(res_blocks)]
        layers += [FrameNorm(channels[-1])]
        self.layers = nn.Sequential(*layers)

    def forward(self, video: Tensor) -> Tensor:
        return self.layers(video)
