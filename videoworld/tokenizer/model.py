"""The video tokenizer of VideoWorld (paper Sec. 3.1, "Video tokenizer"; PAPER.md pipeline step 1).

A per-frame convolutional autoencoder in the VQGAN / MAGVIT style whose bottleneck is quantised
with FSQ (Mentzer et al. 2023, arXiv 2309.15505; implementation: ``vector_quantize_pytorch.FSQ``).
The encoder maps a frame ``[N, 3, S, S]`` (values in [-1, 1]) to ``len(levels)`` channels on an
``h x w`` grid, FSQ rounds every channel to its level set, and the token id of a grid cell is the
mixed-radix number of its rounded digits (``prod(levels)`` ids). The decoder maps the quantised
latents back to pixels. The paper's release uses levels [8,8,8,5,5,5] and a 4x4 grid at 256 px
(six downsamples); the grid here follows from ``image_size / 2**len(channel_mult)``.

Also here: the patch discriminator used by the optional adversarial term (VQGAN's PatchGAN
critic, Isola et al. 2017). No Lightning in this file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import torch
from einops import rearrange
from torch import Tensor, nn
from vector_quantize_pytorch import FSQ


@dataclass
class TokenizerConfig:
    """Shape of the tokenizer network."""

    image_size: int = 64
    """Frame side S in pixels (frames are square)."""
    grid: int = 8
    """Token grid side: each frame becomes grid x grid tokens; S / grid must be a power of two."""
    levels: list[int] = field(default_factory=lambda: [8, 6, 5])
    """FSQ levels per latent channel; the codebook has prod(levels) ids."""
    channels: int = 32
    """Width of the first (full-resolution) stage."""
    channel_mult: list[int] = field(default_factory=lambda: [1, 2, 2])
    """Width multiplier of each downsampling stage; its length must be log2(S / grid)."""
    num_res_blocks: int = 1
    """Residual blocks per stage."""
    norm_groups: int = 8
    """GroupNorm groups (must divide every stage width)."""

    def __post_init__(self) -> None:
        ratio = self.image_size / self.grid
        n_down = int(round(math.log2(ratio))) if ratio >= 1 else -1
        if self.image_size % self.grid or 2**n_down != ratio:
            raise ValueError(
                f"image_size {self.image_size} / grid {self.grid} must be a power of two (it is "
                f"{ratio:g}): choose grid among "
                f"{[self.image_size >> k for k in range(1, 7) if self.image_size % (1 << k) == 0]}"
            )
        if len(self.channel_mult) != n_down:
            raise ValueError(
                f"channel_mult {self.channel_mult} has {len(self.channel_mult)} stages but "
                f"image_size {self.image_size} -> grid {self.grid} needs {n_down} downsamples: "
                f"give channel_mult {n_down} entries"
            )
        for width in [self.channels * m for m in self.channel_mult]:
            if width % self.norm_groups:
                raise ValueError(
                    f"stage width {width} is not divisible by norm_groups {self.norm_groups}"
                )


def _norm(channels: int, groups: int) -> nn.GroupNorm:
    return nn.GroupNorm(groups, channels, eps=1e-6)


class ResBlock(nn.Module):
    """GroupNorm-SiLU-conv twice with a (1x1 when widths differ) skip connection."""

    def __init__(self, cin: int, cout: int, groups: int) -> None:
        super().__init__()
        self.body = nn.Sequential(
            _norm(cin, groups), nn.SiLU(), nn.Conv2d(cin, cout, 3, padding=1),
            _norm(cout, groups), nn.SiLU(), nn.Conv2d(cout, cout, 3, padding=1),
        )  # fmt: skip
        self.skip = nn.Identity() if cin == cout else nn.Conv2d(cin, cout, 1)

    def forward(self, x: Tensor) -> Tensor:
        return self.skip(x) + self.body(x)


class Encoder(nn.Module):
    """Frame [N, 3, S, S] -> continuous latents [N, len(levels), grid, grid]."""

    def __init__(self, cfg: TokenizerConfig) -> None:
        super().__init__()
        widths = [cfg.channels] + [cfg.channels * m for m in cfg.channel_mult]
        layers: list[nn.Module] = [nn.Conv2d(3, widths[0], 3, padding=1)]
        for cin, cout in zip(widths[:-1], widths[1:]):
            layers.append(nn.Conv2d(cin, cout, 4, stride=2, padding=1))  # downsample x2
            layers += [ResBlock(cout, cout, cfg.norm_groups) for _ in range(cfg.num_res_blocks)]
        layers += [
            ResBlock(widths[-1], widths[-1], cfg.norm_groups),
            _norm(widths[-1], cfg.norm_groups),
            nn.SiLU(),
            nn.Conv2d(widths[-1], len(cfg.levels), 1),
        ]
        self.net = nn.Sequential(*layers)

    def forward(self, x: Tensor) -> Tensor:
        return self.net(x)


class Decoder(nn.Module):
    """Quantised latents [N, len(levels), grid, grid] -> frame [N, 3, S, S] (values ~[-1, 1])."""

    def __init__(self, cfg: TokenizerConfig) -> None:
        super().__init__()
        widths = [cfg.channels] + [cfg.channels * m for m in cfg.channel_mult]
        layers: list[nn.Module] = [
            nn.Conv2d(len(cfg.levels), widths[-1], 3, padding=1),
            ResBlock(widths[-1], widths[-1], cfg.norm_groups),
        ]
        for cin, cout in zip(widths[:0:-1], widths[-2::-1]):
            layers += [ResBlock(cin, cin, cfg.norm_groups) for _ in range(cfg.num_res_blocks)]
            layers += [
                nn.Upsample(scale_factor=2, mode="nearest"),
                nn.Conv2d(cin, cout, 3, padding=1),
            ]
        layers += [_norm(widths[0], cfg.norm_groups), nn.SiLU()]
        self.net = nn.Sequential(*layers)
        self.conv_out = nn.Conv2d(widths[0], 3, 3, padding=1)

    @property
    def last_layer(self) -> Tensor:
        """Weight of the output conv (the adaptive GAN weight is measured on its gradients)."""
        return self.conv_out.weight

    def forward(self, z: Tensor) -> Tensor:
        return self.conv_out(self.net(z))


class FrameTokenizer(nn.Module):
    """Encoder + FSQ + decoder: the frozen frame tokenizer of VideoWorld (paper Sec. 3.1).

    ``encode`` gives token ids ``[N, grid, grid]`` (long), ``decode`` the pixels they stand for;
    ``forward`` returns the reconstruction, the quantised latents and the ids in one pass. FSQ runs
    in float32 even under autocast (its rounding must not see bf16 noise), and the encoder's last
    conv already has ``len(levels)`` channels, so FSQ needs no projections.
    """

    def __init__(self, cfg: TokenizerConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.encoder = Encoder(cfg)
        self.decoder = Decoder(cfg)
        self.fsq = FSQ(levels=list(cfg.levels), dim=len(cfg.levels), channel_first=True)

    @property
    def codebook_size(self) -> int:
        return self.fsq.codebook_size

    def check_input(self, x: Tensor) -> None:
        s = self.cfg.image_size
        if x.ndim != 4 or x.shape[1] != 3 or x.shape[-2:] != (s, s):
            raise ValueError(
                f"tokenizer expects frames [N, 3, {s}, {s}], got {tuple(x.shape)}: frames of another "
                f"size need model.init_args.image_size set to their side (and a grid that divides it)"
            )

    def quantize(self, z: Tensor) -> tuple[Tensor, Tensor]:
        """Continuous latents [N, D, h, w] -> (quantised latents [N, D, h, w], ids [N, h, w])."""
        with torch.autocast(device_type=z.device.type, enabled=False):
            zq, ids = self.fsq(z.float())
        return zq, ids.long()

    def forward(self, x: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """x [N, 3, S, S] in [-1, 1] -> (reconstruction [N, 3, S, S], latents, ids [N, h, w])."""
        self.check_input(x)
        zq, ids = self.quantize(self.encoder(x))
        return self.decoder(zq), zq, ids

    @torch.no_grad()
    def encode(self, x: Tensor) -> Tensor:
        self.check_input(x)
        return self.quantize(self.encoder(x))[1]

    def ids_to_latents(self, ids: Tensor) -> Tensor:
        """Token ids [N, h, w] -> quantised latents [N, D, h, w] (the FSQ implicit codebook)."""
        codes = self.fsq.indices_to_codes(ids.long())  # [N, D, h, w] for image-shaped ids
        if codes.shape[1] != len(self.cfg.levels):  # older FSQ versions keep channels last
            codes = rearrange(codes, "n h w d -> n d h w")
        return codes

    @torch.no_grad()
    def decode(self, ids: Tensor) -> Tensor:
        """Token ids [N, h, w] -> frames [N, 3, S, S] in [-1, 1] (not clamped)."""
        if ids.min() < 0 or ids.max() >= self.codebook_size:
            raise ValueError(
                f"token ids must lie in [0, {self.codebook_size}), got [{int(ids.min())}, "
                f"{int(ids.max())}]: were they made by a tokenizer with other levels?"
            )
        return self.decoder(self.ids_to_latents(ids))


class PatchDiscriminator(nn.Module):
    """PatchGAN critic: strided convs to one logit per patch (used by the optional hinge loss)."""

    def __init__(self, channels: int = 32, layers: int = 3) -> None:
        super().__init__()
        mods: list[nn.Module] = [nn.Conv2d(3, channels, 4, stride=2, padding=1), nn.LeakyReLU(0.2)]
        width = channels
        for k in range(1, layers):
            nxt = channels * min(2**k, 8)
            mods += [
                nn.Conv2d(width, nxt, 4, stride=2 if k < layers - 1 else 1, padding=1),
                nn.GroupNorm(8 if nxt % 8 == 0 else 1, nxt),
                nn.LeakyReLU(0.2),
            ]
            width = nxt
        mods.append(nn.Conv2d(width, 1, 4, stride=1, padding=1))
        self.net = nn.Sequential(*mods)

    def forward(self, x: Tensor) -> Tensor:
        return self.net(x)
