"""The auto-regressive transformer of VideoWorld (paper Sec. 3.3): a Llama-style decoder.

Pre-norm blocks of RMSNorm -> causal self-attention with rotary position embedding (RoPE,
``F.scaled_dot_product_attention``) -> RMSNorm -> SwiGLU MLP, a final RMSNorm and an output head
(optionally tied to the token embedding). The model returns hidden states; :meth:`Transformer.logits`
projects them onto one id range ``[lo, hi)`` of the joint vocabulary (see
:mod:`videoworld.ar.vocab`), which is how training restricts the softmax to a target's kind and
how generation decodes under constraints. A :class:`KVCache` makes generation O(T) per token.

No Lightning here: :mod:`videoworld.ar.module` adds the losses, optimiser and logging.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from einops import rearrange
from torch import nn


@dataclass(frozen=True)
class TransformerConfig:
    """Size of the decoder (configs: smoke tiny, CPU default, paper 50M/150M/300M)."""

    d_model: int = 256
    """width of the residual stream"""
    n_layers: int = 4
    """number of transformer blocks"""
    n_heads: int = 4
    """attention heads (d_model must divide by it)"""
    ffn_hidden: int = 0
    """SwiGLU hidden width; 0 = 8/3 * d_model rounded up to a multiple of 64 (Llama)"""
    rope_base: float = 10000.0
    """RoPE frequency base"""
    norm_eps: float = 1e-5
    """RMSNorm epsilon"""
    tie_embeddings: bool = True
    """share the token embedding and the output head"""
    max_seq_len: int = 1024
    """longest sequence (RoPE table and KV-cache size)"""
    dropout: float = 0.0
    """dropout on attention and MLP outputs (training only)"""
    cpu_attention: str = "fp32"
    """attention on the CPU under bf16 autocast: ``fp32``, the fused flash kernel in float32 (in
    bf16 that kernel is ~2x slower); ``bf16``, explicit causal matmuls and a softmax in bf16, ~2x
    faster than the fp32 kernel at the CPU default's shapes (docs/BENCHMARKS.md, "AR
    transformer", session 32). Without autocast (fp32 weights, inference), with a KV cache and
    on GPUs both run the fused kernel in the activations' dtype."""

    @property
    def hidden(self) -> int:
        if self.ffn_hidden:
            return self.ffn_hidden
        return 64 * math.ceil(8 * self.d_model / 3 / 64)


class RMSNorm(nn.Module):
    def __init__(self, dim: int, eps: float) -> None:
        super().__init__()
        self.weight = nn.Parameter(torch.ones(dim))
        self.eps = eps

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not torch.is_grad_enabled():  # one fused kernel: the fastest for decoding
            return F.rms_norm(x, (x.shape[-1],), self.weight.to(x.dtype), self.eps)
        # written out for training: faster on CPU than F.rms_norm's backward at our shapes
        xf = x.float()
        normed = xf * torch.rsqrt(xf.pow(2).mean(-1, keepdim=True) + self.eps)
        return normed.to(x.dtype) * self.weight.to(x.dtype)


def rope_tables(head_dim: int, max_len: int, base: float) -> torch.Tensor:
    """Rotations of the rotary embedding (adjacent pairs) as ``(cos, sin)``: [max_len, head_dim/2, 2]
    float32."""
    inv = 1.0 / base ** (torch.arange(0, head_dim, 2, dtype=torch.float64) / head_dim)
    angles = torch.outer(torch.arange(max_len, dtype=torch.float64), inv)
    return torch.stack([angles.cos(), angles.sin()], -1).float()


def apply_rope(x: torch.Tensor, rot: torch.Tensor) -> torch.Tensor:
    """Rotate ``x`` [..., T, head_dim] (q and k stacked in the leading dims) by the rotations of its
    positions ``rot`` [T, head_dim/2, 2]; computed in float32, returned in float32. Written in
    real arithmetic (the complex product), which ``torch.compile`` can fuse."""
    x0, x1 = rearrange(x.float(), "... (d two) -> two ... d", two=2)
    cos, sin = rot.unbind(-1)
    out = torch.stack([x0 * cos - x1 * sin, x0 * sin + x1 * cos], -1)
    return rearrange(out, "... d two -> ... (d two)")


class KVCache:
    """Keys and values of the positions seen so far, per layer, preallocated to ``max_len``."""

    def __init__(self, n_layers: int) -> None:
        self.k: list[torch.Tensor | None] = [None] * n_layers
        self.v: list[torch.Tensor | None] = [None] * n_layers
        self.pos = 0  # positions already stored (advanced by Transformer.forward)

    def update(self, layer: int, k: torch.Tensor, v: torch.Tensor, max_len: int):
        """Store k, v [B, heads, T, hd] at ``pos`` and return all keys/values up to pos + T."""
        if self.k[layer] is None:
            shape = (*k.shape[:2], max_len, k.shape[-1])
            self.k[layer] = k.new_empty(shape)
            self.v[layer] = v.new_empty(shape)
        end = self.pos + k.shape[2]
        if end > max_len:
            raise ValueError(
                f"KV cache holds {max_len} positions, asked for {end}: raise max_seq_len"
            )
        self.k[layer][:, :, self.pos : end] = k
        self.v[layer][:, :, self.pos : end] = v
        return self.k[layer][:, :, :end], self.v[layer][:, :, :end]

    def repeat_interleave(self, k: int) -> KVCache:
        """Each row's keys and values ``k`` times in a row (row b -> rows b*k .. b*k+k-1), in
        place: ``k`` continuations of one prefix share its forward pass (branching on z^1)."""
        self.k = [None if t is None else t.repeat_interleave(k, 0) for t in self.k]
        self.v = [None if t is None else t.repeat_interleave(k, 0) for t in self.v]
        return self


CPU_ATTENTION = ("fp32", "bf16")


class Attention(nn.Module):
    def __init__(self, cfg: TransformerConfig) -> None:
        super().__init__()
        if cfg.d_model % cfg.n_heads:
            raise ValueError(f"d_model {cfg.d_model} does not divide into n_heads {cfg.n_heads}")
        if cfg.cpu_attention not in CPU_ATTENTION:
            raise ValueError(
                f"cpu_attention={cfg.cpu_attention!r} is not known: use one of {CPU_ATTENTION}"
            )
        self.cpu_bf16 = cfg.cpu_attention == "bf16"
        self.heads = cfg.n_heads
        self.qkv = nn.Linear(cfg.d_model, 3 * cfg.d_model, bias=False)
        self.out = nn.Linear(cfg.d_model, cfg.d_model, bias=False)
        self.dropout = cfg.dropout

    def forward(self, x, rot, cache: KVCache | None, layer: int, max_len: int):
        qkv = rearrange(self.qkv(x), "b t (three h d) -> three b h t d", three=3, h=self.heads)
        q, k = apply_rope(qkv[:2], rot).unbind(0)  # RoPE runs in float32
        v, cpu = qkv[2], x.device.type == "cpu"
        t, pos = x.shape[1], cache.pos if cache is not None else 0
        p = self.dropout if self.training else 0.0
        if cpu and self.cpu_bf16 and v.dtype == torch.bfloat16 and cache is None:
            y = self._attend_matmul(q.to(v.dtype), k.to(v.dtype), v, p)
        else:
            # on the CPU in fp32 (the CPU flash kernel is ~2x slower in bf16), elsewhere as is
            dtype = q.dtype if cpu else v.dtype
            q, k, v = q.to(dtype), k.to(dtype), v.to(dtype)
            if cache is not None:
                k, v = cache.update(layer, k, v, max_len)
            with torch.autocast("cpu", enabled=False) if cpu else contextlib.nullcontext():
                y = self._attend(q, k, v, pos, t, p)
        y = self.out(rearrange(y, "b h t d -> b t (h d)"))
        return F.dropout(y, p, True) if p else y

    @staticmethod
    def _attend_matmul(q, k, v, p: float) -> torch.Tensor:
        """Causal attention over a whole sequence as two matmuls and a softmax in q's dtype."""
        t = q.shape[-2]
        scores = (q @ k.transpose(-1, -2)) * q.shape[-1] ** -0.5
        causal = torch.ones(t, t, dtype=torch.bool, device=q.device).tril()
        att = torch.softmax(scores.masked_fill(~causal, float("-inf")), dim=-1)
        return F.dropout(att, p, True) @ v if p else att @ v

    @staticmethod
    def _attend(q, k, v, pos: int, t: int, p: float) -> torch.Tensor:
        if pos == 0:
            y = F.scaled_dot_product_attention(q, k, v, is_causal=True, dropout_p=p)
        elif t == 1 and not p:  # one new position: three small ops beat the fused kernel's set-up
            att = torch.softmax((q @ k.transpose(-1, -2)) * q.shape[-1] ** -0.5, dim=-1)
            y = att @ v
        else:  # a block of new positions after a cached prefix
            rows = torch.arange(pos, pos + t, device=q.device)[:, None]
            mask = torch.arange(pos + t, device=q.device)[None, :] <= rows
            y = F.scaled_dot_product_attention(q, k, v, attn_mask=mask, dropout_p=p)
        return y


class SwiGLU(nn.Module):
    def __init__(self, cfg: TransformerConfig) -> None:
        super().__init__()
        self.gate_up = nn.Linear(cfg.d_model, 2 * cfg.hidden, bias=False)
        self.down = nn.Linear(cfg.hidden, cfg.d_model, bias=False)
        self.dropout = cfg.dropout

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        gate, up = self.gate_up(x).chunk(2, dim=-1)
        y = self.down(F.silu(gate) * up)
        return F.dropout(y, self.dropout, True) if self.dropout and self.training else y


class Block(nn.Module):
    def __init__(self, cfg: TransformerConfig) -> None:
        super().__init__()
        self.norm1 = RMSNorm(cfg.d_model, cfg.norm_eps)
        self.attn = Attention(cfg)
        self.norm2 = RMSNorm(cfg.d_model, cfg.norm_eps)
        self.mlp = SwiGLU(cfg)

    def forward(self, x, rot, cache, layer, max_len):
        x = x + self.attn(self.norm1(x), rot, cache, layer, max_len)
        return x + self.mlp(self.norm2(x))


class Transformer(nn.Module):
    """Llama-style decoder over the joint vocabulary of frame tokens, latent codes and specials
    (paper Sec. 3.3). ``forward(ids)`` -> final hidden states; :meth:`logits` projects them onto an
    id range. The robot layout's ``<instr>`` positions (``instr_token``) take the mean of the learned
    word embeddings of the instruction instead of a token embedding.

    Args:
        cfg: sizes.
        vocab_size: ids of the joint vocabulary.
        num_words: instruction word vocabulary (0: no instructions, Go).
        instr_token: the id whose embedding the instruction replaces (-1: none).
    """

    def __init__(
        self, cfg: TransformerConfig, vocab_size: int, num_words: int = 0, instr_token: int = -1
    ) -> None:
        super().__init__()
        self.cfg = cfg
        self.embed = nn.Embedding(vocab_size, cfg.d_model)
        self.instr = (
            nn.EmbeddingBag(num_words, cfg.d_model, mode="mean", padding_idx=0)
            if num_words
            else None
        )
        self.instr_token = instr_token
        self.blocks = nn.ModuleList(Block(cfg) for _ in range(cfg.n_layers))
        self.norm = RMSNorm(cfg.d_model, cfg.norm_eps)
        self.head = None if cfg.tie_embeddings else nn.Linear(cfg.d_model, vocab_size, bias=False)
        rot = rope_tables(cfg.d_model // cfg.n_heads, cfg.max_seq_len, cfg.rope_base)
        # (cos, sin) pairs, not part of the checkpoint; read back in float32 by forward
        self.register_buffer("rot", rot, persistent=False)
        self.reset_parameters()

    def reset_parameters(self) -> None:
        std = 0.02
        for name, p in self.named_parameters():
            if p.dim() < 2:
                continue
            scale = (
                1 / math.sqrt(2 * self.cfg.n_layers)
                if name.endswith(("out.weight", "down.weight"))
                else 1.0
            )
            nn.init.normal_(p, 0.0, std * scale)

    @property
    def head_weight(self) -> torch.Tensor:
        return self.embed.weight if self.head is None else self.head.weight

    def forward(
        self,
        ids: torch.Tensor,
        cache: KVCache | None = None,
        words: torch.Tensor | None = None,
        extra: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """``ids`` [B, T] (the next T positions after ``cache.pos`` when a cache is given);
        ``words`` [B, n_words] instruction word ids (robot); ``extra`` [B, T, d_model] added to
        the input embeddings (the oracle's proprioception) -> hidden states [B, T, d_model]."""
        pos = cache.pos if cache is not None else 0
        t = ids.shape[1]
        if pos + t > self.cfg.max_seq_len:
            raise ValueError(
                f"sequence of {pos + t} positions exceeds max_seq_len {self.cfg.max_seq_len}"
            )
        x = self.embed(ids)
        if self.instr is not None and words is not None:
            where = (ids == self.instr_token).unsqueeze(-1)
            x = torch.where(where, self.instr(words).unsqueeze(1).to(x.dtype), x)
        if extra is not None:
            x = x + extra.to(x.dtype)
        rot = self.rot[pos : pos + t].float()
        for i, block in enumerate(self.blocks):
            x = block(x, rot, cache, i, self.cfg.max_seq_len)
        if cache is not None:
            cache.pos += t
        return self.norm(x)

    def logits(self, hidden: torch.Tensor, lo: int = 0, hi: int | None = None) -> torch.Tensor:
        """Logits of ids ``[lo, hi)`` only (the whole vocabulary by default)."""
        return F.linear(hidden, self.head_weight[lo:hi])

    def new_cache(self) -> KVCache:
        return KVCache(self.cfg.n_layers)

    def num_params(self, embeddings: bool = False) -> int:
        n = sum(p.numel() for p in self.parameters())
        return (
            n
            if embeddings
            else n - self.embed.weight.numel() - (self.head.weight.numel() if self.head else 0)
        )
