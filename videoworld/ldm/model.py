"""The Latent Dynamics Model (LDM) of VideoWorld, supplement Alg. 1 (Ren et al., CVPR 2025).

A clip of 1+H frames goes through

1. an encoder of time-causal 3D convolutions with down-scale layers -> features
   ``f [B, 1+H, h', w', C]`` (Alg. 1 lines 1-6): the features of frame k depend on frames 0..k only;
2. H learnable queries; query h (1-based, the change to frame h) cross-attends only to the
   features of frames 0..h, with an image position embedding on the keys, then an MLP
   -> ``z [B, H, C]`` (Alg. 1 lines 7-16, ``ldm_qformer``). The OCR'd pseudo code slices
   ``f[:(1+h)]`` with a 0-based h, which would give the first query frame 0 alone and no change to
   see; we read it as "step h sees frames 0..h" with h = 1..H, the paper's causal statement;
3. FSQ (``vector_quantize_pytorch.FSQ(levels, dim=C)``: C -> len(levels) dims, rounded, -> C),
   the bottleneck that stops the codes from copying the future frames (Alg. 1 line 28);
4. a decoder: the first frame's features and the H codes broadcast over h' x w'
   (repeat_interleave), concatenated on time, time-causal 3D convolutions with up-scale layers
   -> a reconstruction of all 1+H frames (Alg. 1 lines 17-25).

Time-causal means each convolution pads ``kt - 1`` frames of zeros in front of the clip only, and
normalisation is per frame (GroupNorm over channels and space of one frame), so no value of frame
k can depend on a later frame. Tensors are channel-first ``[B, C, T, H, W]`` inside the
convolutions; pixels are float in [-1, 1].
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from einops import rearrange, repeat
from torch import Tensor, nn
from vector_quantize_pytorch import FSQ

from videoworld.ldm.blocks import CausalConv3d, Encoder, FrameNorm, ResBlock


def change_weighted_mse(recon: Tensor, x: Tensor, change_weight: float = 0.0) -> Tensor:
    """MSE over clips ``[B, T, C, H, W]`` (the paper's loss when ``change_weight`` is 0), else a
    weighted mean with per-pixel weights ``1 + change_weight * mean_c |x_t - x_0|``: pixels that
    differ from the first frame (new stones, captures, a moving arm) count more. Pixels only."""
    if not change_weight:
        return F.mse_loss(recon, x)
    change = (x - x[:, :1]).abs().mean(2, keepdim=True)
    w = 1.0 + change_weight * change
    return ((recon - x).pow(2) * w).sum() / (w.sum() * x.shape[2])


def step_batchnorm(bn: nn.BatchNorm1d, z: Tensor) -> Tensor:
    """BatchNorm of ``z [B, h, d]`` with statistics per step and channel over the batch only (never
    over steps); ``bn`` holds ``H * d`` channels and a clip of ``h <= H`` steps uses the first
    ``h * d`` (views of the running statistics, so they update in place)."""
    b, h, d = z.shape
    n = h * d
    return F.batch_norm(
        z.reshape(b, n),
        bn.running_mean[:n],
        bn.running_var[:n],
        bn.weight[:n],
        bn.bias[:n],
        bn.training,
        bn.momentum,
        bn.eps,
    ).reshape(z.shape)


class QueryFormer(nn.Module):
    """H learnable queries; query h cross-attends to the features of frames 0..h only, keys carrying
    a learned image position embedding (row x column, plus the frame index), then an MLP
    (Alg. 1 ``ldm_qformer``). features [B, C, 1+H, h', w'] -> z [B, H, C].

    ``change_values`` (not in Alg. 1): the values of frames 1..h are their feature difference to
    frame 0 (``change_reference: first``) or to the frame before (``previous``: frame k's value
    is then the change that step k brought) and their keys get that difference added, so
    averaging over many positions does not wash out a one-stone change under the common board
    (still causal: frames 0..h only); with ``change_only`` the first frame's values are zero, so
    frame 0 is a "no change" sink and z carries the change alone, not the board it happened on
    (the decoder has that board already). ``value_pe`` (not in Alg. 1): the values are multiplied by
    ``1 +`` a learned image position embedding, so the single attention layer (even a uniform
    average) passes on *where* the change is, not only what it looks like.
    ``code_gain`` > 0: LayerNorm on z, times a learnable gain initialised to it, before FSQ."""

    def __init__(
        self,
        H: int,
        dim: int,
        grid: int,
        heads: int,
        mlp_ratio: int = 2,
        change_values: bool = False,
        code_gain: float = 0.0,
        code_batchnorm: bool = False,
        change_reference: str = "first",
        value_pe: bool = False,
        change_only: bool = False,
    ) -> None:
        super().__init__()
        if change_reference not in ("first", "previous"):
            raise ValueError(
                f"change_reference must be 'first' or 'previous', got {change_reference!r}"
            )
        self.H, self.heads, self.change_values = H, heads, change_values
        self.change_reference = change_reference
        self.change_only = change_only
        self.queries = nn.Parameter(torch.randn(H, dim) * 0.02)
        self.image_pe = nn.Parameter(torch.randn(grid * grid, dim) * 0.02)
        self.frame_pe = nn.Parameter(torch.randn(1 + H, dim) * 0.02)
        # one attention layer returns a mix of values: without a position in the values, the
        # output says what changed but not where
        self.value_pe = nn.Parameter(torch.randn(grid * grid, dim)) if value_pe else None
        self.norm_q, self.norm_kv = nn.LayerNorm(dim), nn.LayerNorm(dim)
        self.to_q, self.to_k, self.to_v = (nn.Linear(dim, dim) for _ in range(3))
        self.to_out = nn.Linear(dim, dim)
        self.mlp = nn.Sequential(
            nn.LayerNorm(dim),
            nn.Linear(dim, mlp_ratio * dim),
            nn.GELU(),
            nn.Linear(mlp_ratio * dim, dim),
        )
        # LayerNorm then a learnable gain before FSQ: at init the MLP output differs between clips
        # by ~1e-2 while an FSQ bin is ~0.25-0.5 wide, so every clip would round to one code
        self.code_norm = nn.LayerNorm(dim) if code_gain else None
        self.code_gain = nn.Parameter(torch.tensor(float(code_gain))) if code_gain else None
        # or BatchNorm with statistics of each step h on its own (over the batch, never over
        # steps): spreads the clips' z over the FSQ bins from the first step
        self.code_bn = nn.BatchNorm1d(H * dim) if code_batchnorm else None
        # step h (1-based) may see frames 0..h: allowed[h-1, t] = t <= h
        allowed = torch.arange(1 + H)[None, :] <= torch.arange(1, H + 1)[:, None]
        self.register_buffer("allowed", allowed, persistent=False)

    def forward(self, f: Tensor) -> Tensor:
        b, _, t, gh, gw = f.shape
        if t > 1 + self.H:
            raise ValueError(
                f"LDM got a clip of {t} frames; it was built for at most 1+H = {1 + self.H}"
            )
        h = t - 1
        tokens = self.norm_kv(rearrange(f, "b c t y x -> b t (y x) c"))
        values = tokens
        if self.change_values:  # frames k >= 1 carry their difference to frame 0 or k-1 (causal)
            ref = tokens[:, :1] if self.change_reference == "first" else tokens[:, :-1]
            change = tokens[:, 1:] - ref
            first = torch.zeros_like(tokens[:, :1]) if self.change_only else tokens[:, :1]
            values = torch.cat([first, change], dim=1)
            tokens = torch.cat([tokens[:, :1], tokens[:, 1:] + change], dim=1)
        key = tokens + self.image_pe[None, None] + self.frame_pe[None, :t, None]
        if self.value_pe is not None:  # times (1 + pe): even a uniform average keeps the place
            values = values * (1 + self.value_pe[None, None])
        k = rearrange(self.to_k(key), "b t n (g d) -> b g (t n) d", g=self.heads)
        v = rearrange(self.to_v(values), "b t n (g d) -> b g (t n) d", g=self.heads)
        q = self.to_q(self.norm_q(self.queries[:h]))
        q = repeat(q, "h (g d) -> b g h d", b=b, g=self.heads)
        mask = repeat(self.allowed[:h, :t], "h t -> h (t n)", n=gh * gw)
        out = F.scaled_dot_product_attention(q, k, v, attn_mask=mask)
        q_h = self.to_out(rearrange(out, "b g h d -> b h (g d)"))  # Alg. 1 line 13
        z = self.mlp(q_h)  # line 14
        if self.code_norm is not None:
            z = self.code_norm(z) * self.code_gain
        if self.code_bn is not None:
            z = step_batchnorm(self.code_bn, z)
        return z


class Decoder(nn.Module):
    """First-frame features + broadcast codes on time -> causal 3D CNN with up-scale layers ->
    frames [B, 3, 1+H, S, S] (Alg. 1 ``decoder``), the encoder mirrored: residual blocks at the
    latent grid with time dilations ``mid_dilations`` (they give the last frame the temporal
    reach back to the first frame's features), nearest x2 up-scales with causal convolutions, and
    a last causal convolution to ``3 * patch^2`` channels rearranged into pixels (depth to
    space). With ``temporal_cumsum`` the output of time t is the sum of the last layer's outputs at
    times 0..t (a parameter-free causal layer, not in Alg. 1): time 0 draws the first frame and
    each later time only the change its code brings, so copying the first frame is the starting
    point instead of something to learn."""

    def __init__(
        self,
        channels: list[int],
        patch: int,
        kt: int,
        res_blocks: int,
        mid_dilations: list[int],
        grid: int,
        position_embedding: bool,
        temporal_cumsum: bool,
        code_map: bool = False,
        code_table: int = 0,
    ) -> None:
        super().__init__()
        top = channels[-1]
        if code_table and not code_map:
            raise ValueError("code_table adds to code_map's output: set code_map: true as well")
        self.code_map = nn.Linear(top, top * grid * grid) if code_map else None
        # a learned [C, h', w'] map per code id (zero at init), added to code_map's output
        self.code_table = nn.Embedding(code_table, top * grid * grid) if code_table else None
        if self.code_table is not None:
            nn.init.zeros_(self.code_table.weight)
        self.patch, self.temporal_cumsum = patch, temporal_cumsum
        self.pe = nn.Parameter(torch.zeros(top, 1, grid, grid)) if position_embedding else None
        self.mid = nn.Sequential(*(ResBlock(top, kt, dilation=d) for d in mid_dilations))
        layers: list[nn.Module] = []
        for c_in, c_out in zip(channels[::-1][:-1], channels[::-1][1:]):
            layers += [
                FrameNorm(c_in),
                nn.SiLU(),
                nn.Upsample(scale_factor=(1, 2, 2), mode="nearest"),
                CausalConv3d(c_in, c_out, (kt, 3, 3)),
            ]
            layers += [ResBlock(c_out, kt) for _ in range(res_blocks)]
        layers += [
            FrameNorm(channels[0]),
            nn.SiLU(),
            CausalConv3d(channels[0], 3 * patch * patch, (1, 3, 3)),
        ]
        self.up = nn.Sequential(*layers)
        if temporal_cumsum:  # every frame starts as the first frame's redraw: no change drawn
            nn.init.zeros_(layers[-1].conv.weight)
            nn.init.zeros_(layers[-1].conv.bias)

    def forward(self, z: Tensor, first_f: Tensor, ids: Tensor | None = None) -> Tensor:
        gh, gw = first_f.shape[-2:]
        if self.code_map is not None:  # a learned map per code instead of one vector everywhere
            m = self.code_map(z)
            if self.code_table is not None:
                if ids is None:
                    raise ValueError("this LDM decoder has a code_table: pass the code ids")
                m = m + self.code_table(ids.long()).to(m.dtype)
            z = rearrange(m, "b h (c y x) -> b c h y x", y=gh, x=gw)
        else:
            z = repeat(z, "b h c -> b c h y x", y=gh, x=gw)  # repeat_interleave over h' and w'
        x = torch.cat([first_f[:, :, None], z], dim=2)
        if self.pe is not None:
            x = x + self.pe
        x = self.up(self.mid(x))
        if self.temporal_cumsum:  # frame t = the sum of the outputs at times 0..t (still causal)
            x = x.cumsum(dim=2)
        return rearrange(x, "b (c p q) t y x -> b c t (y p) (x q)", p=self.patch, q=self.patch)


class LatentDynamicsModel(nn.Module):
    """The whole LDM of supplement Alg. 1: ``forward(video)`` returns the reconstruction of all
    1+H frames, the quantised codes ``z [B, H, C]`` and their FSQ ids ``[B, H]``.

    Args:
        H: prediction steps (codes per clip); clips have 1+H frames.
        image_size: frame side S in pixels.
        patch: the first down-scale (patch embedding) factor.
        channels: encoder widths after the patch embedding and each further x2 down-scale; the
            last is the code width C; the latent grid is S / (patch * 2^(len(channels) - 1)).
        levels: FSQ levels (codebook size = their product).
        kt: temporal kernel of every causal convolution.
        res_blocks: residual blocks per scale in encoder and decoder.
        mid_dilations: time dilations of the decoder's residual blocks at the latent grid.
        heads: attention heads of the query former.
        decoder_pe: add a learned position embedding to the decoder input (not in Alg. 1: the
            broadcast codes carry no position, which the decoder then has to find from the
            first frame's features alone).
        temporal_cumsum: frame t is the running sum over time of the decoder's last layer (not
            in Alg. 1; see :class:`Decoder`).
        change_values: the query former's keys and values of frames 1..h carry their feature
            difference to frame 0 (see :class:`QueryFormer`; causal: frame 0 <= h).
        code_gain: if > 0, LayerNorm on z then a learnable scalar gain initialised to this value,
            before FSQ (0 = none, z straight into FSQ as in Alg. 1).
        code_batchnorm: BatchNorm of z before FSQ, statistics per step h over the batch (not in
            Alg. 1); in eval mode its running statistics, so each clip's codes are its own.
        change_reference: ``first`` or ``previous``, the frame that ``change_values`` subtracts.
        code_map: each code goes to the decoder as a learned linear map to a ``[C, h', w']``
            latent instead of Alg. 1's one vector repeated over ``h' x w'`` (a code can then say
            where the change is without the convolutions having to learn a position lookup).
        change_only: with ``change_values``, the first frame's values are zero (see
            :class:`QueryFormer`).
        value_pe: the query former's values are multiplied by a position embedding (see
            :class:`QueryFormer`).
        first_frame_skip: add the first frame's pixels to every reconstructed frame (not in
            Alg. 1, where the decoder redraws frame 0 from its features; the codes stay the only
            route for the future frames, so the bottleneck is unchanged).
        fsq_batchnorm: BatchNorm (statistics per step h, over the batch) between FSQ's
            ``project_in`` and its tanh bound (not in Alg. 1): every FSQ dimension then spreads over
            its levels instead of a few bins; ``code_batchnorm`` normalises the C-wide z before the
            projection, which leaves the scale of the ``len(levels)`` projected dims free.
        code_table: with ``code_map``, a learned ``[C, h', w']`` map per code id (an embedding
            of ``num_codes`` rows, zero at init) is added to the code's map (not in Alg. 1). The
            linear ``code_map`` of ``len(levels)`` quantised numbers can only draw a combination
            of ``len(levels)`` maps, so a code has to be laid out in a way a linear map can
            read; the table lets the decoder draw any picture for any id. The encoder still
            learns only through the quantised vector (straight-through), and the codes stay the
            only route for the future frames: the bottleneck is unchanged.
    """

    def __init__(
        self,
        H: int = 5,
        image_size: int = 64,
        patch: int = 4,
        channels: tuple[int, ...] = (32, 64),
        levels: tuple[int, ...] = (8, 5, 5, 5),
        kt: int = 3,
        res_blocks: int = 1,
        mid_dilations: tuple[int, ...] = (1, 2),
        heads: int = 4,
        decoder_pe: bool = False,
        temporal_cumsum: bool = False,
        change_values: bool = False,
        code_gain: float = 0.0,
        code_batchnorm: bool = False,
        change_reference: str = "first",
        value_pe: bool = False,
        change_only: bool = False,
        first_frame_skip: bool = False,
        code_map: bool = False,
        fsq_batchnorm: bool = False,
        code_table: bool = False,
    ) -> None:
        super().__init__()
        channels, levels = list(channels), list(levels)
        self.first_frame_skip = first_frame_skip
        scale = patch * 2 ** (len(channels) - 1)
        if image_size % scale:
            raise ValueError(
                f"image_size {image_size} is not divisible by patch * 2^(len(channels) - 1) = "
                f"{scale} (a x2 down-scale per entry of channels after the first)"
            )
        dim = channels[-1]
        if dim % heads:
            raise ValueError(f"code width channels[-1] = {dim} is not divisible by heads = {heads}")
        self.H, self.image_size, self.grid = H, image_size, image_size // scale
        self.encoder = Encoder(channels, patch, kt, res_blocks)
        self.qformer = QueryFormer(
            H,
            dim,
            self.grid,
            heads,
            change_values=change_values,
            code_gain=code_gain,
            code_batchnorm=code_batchnorm,
            change_reference=change_reference,
            value_pe=value_pe,
            change_only=change_only,
        )
        self.fsq = FSQ(levels=levels, dim=dim)
        self.fsq_bn = nn.BatchNorm1d(H * len(levels)) if fsq_batchnorm else None
        self.decoder = Decoder(
            channels,
            patch,
            kt,
            res_blocks,
            list(mid_dilations),
            self.grid,
            decoder_pe,
            temporal_cumsum,
            code_map,
            self.fsq.codebook_size if code_table else 0,
        )
        # (with first_frame_skip and temporal_cumsum no frame needs the first frame's features)
        reach = 1 + sum(m.time_pad for m in self.decoder.modules() if isinstance(m, CausalConv3d))
        if reach < 1 + H and not (first_frame_skip and temporal_cumsum):
            raise ValueError(
                f"the decoder's temporal reach is {reach} frames < 1+H = {1 + H}: the last "
                f"frame could not see the first frame's features; add or widen mid_dilations"
            )

    @property
    def num_codes(self) -> int:
        return self.fsq.codebook_size

    def encode(self, video: Tensor) -> tuple[Tensor, Tensor]:
        """video [B, 1+H, 3, S, S] in [-1, 1] -> (z before FSQ [B, H, C], features [B, C, 1+H, h', w'])."""
        f = self.encoder(rearrange(video, "b t c y x -> b c t y x"))
        return self.qformer(f), f

    def quantize(self, z: Tensor) -> tuple[Tensor, Tensor]:
        """z [B, H, C] -> (quantised z projected back to C, ids [B, H] long).

        Always in fp32, also under bf16 autocast (``precision: bf16-mixed``): a bf16
        ``project_in`` would round values near FSQ's bin edges and move codes with the precision."""
        with torch.autocast(z.device.type, enabled=False):
            return self._quantize(z.float())

    def _quantize(self, z: Tensor) -> tuple[Tensor, Tensor]:
        if self.fsq_bn is None:
            zq, ids = self.fsq(z.float())
            return zq, ids.long()
        # FSQ's own steps, with a per-step BatchNorm between project_in and the bound
        u = step_batchnorm(self.fsq_bn, self.fsq.project_in(z.float()))
        codes = self.fsq.quantize(u)
        return self.fsq.project_out(codes), self.fsq.codes_to_indices(codes).long()

    def decode(
        self,
        zq: Tensor,
        first_f: Tensor,
        first_frame: Tensor | None = None,
        ids: Tensor | None = None,
    ) -> Tensor:
        """zq [B, H, C], first_f [B, C, h', w'] -> reconstruction [B, 1+H, 3, S, S]. With
        ``first_frame_skip`` the first frame's pixels ``first_frame [B, 3, S, S]`` are added to
        every output frame (the decoder then draws changes only)."""
        out = self.decoder(zq.to(first_f.dtype), first_f, ids)
        out = rearrange(out, "b c t y x -> b t c y x")
        if self.first_frame_skip:
            if first_frame is None:
                raise ValueError("this LDM has first_frame_skip: pass first_frame to decode()")
            out = out + first_frame[:, None].to(out.dtype)
        return out

    def ids_to_codes(self, ids: Tensor) -> Tensor:
        """ids [..., H] -> FSQ code vectors [..., H, len(levels)] (in [-1, 1], before project_out)."""
        return self.fsq.implicit_codebook[ids.long()]

    def ids_to_z(self, ids: Tensor) -> Tensor:
        """ids [..., H] -> quantised z projected back to the code width C (the decoder's input)."""
        return self.fsq.indices_to_codes(ids.long())

    def forward(self, video: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        z, f = self.encode(video)
        zq, ids = self.quantize(z)
        return self.decode(zq, f[:, :, 0], video[:, 0], ids), zq, ids
