"""Transformer blocks: the MM-DiT multimodal block (two streams, one joint attention) and the
motion-centric refinement block (one stream). Both are built from the same per-stream layer, so the
generator's second half and the estimation module share one implementation.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from odoriko_core.model.layers import FeedForward, modulate

__all__ = ["MultimodalBlock", "RefinementBlock", "StreamLayer", "joint_attention"]


def joint_attention(q: Tensor, k: Tensor, v: Tensor, *, key_mask: Tensor, num_heads: int, dropout_p: float) -> Tensor:
    """Softmax attention of (B, S, D) queries over all keys, masking invalid keys (B, S) bool.

    Every sequence holds at least one always-valid key (the global or shape token), so no query row
    is fully masked and the output never contains NaN, even at padded frames.
    """
    batch, length, dim = q.shape
    q, k, v = (x.view(batch, -1, num_heads, dim // num_heads).transpose(1, 2) for x in (q, k, v))
    out = F.scaled_dot_product_attention(q, k, v, attn_mask=key_mask[:, None, None, :], dropout_p=dropout_p)
    return out.transpose(1, 2).reshape(batch, length, dim)


class StreamLayer(nn.Module):
    """One token stream of a block: adaLN-modulated pre-norm attention projections and feed-forward.

    The attention itself is done by the caller, possibly jointly with another stream. With
    ``attention_output=False`` the stream only supplies keys and values (its tokens are not read after
    this block), like SD3's last ``context_pre_only`` block; this leaves no unused parameter behind.
    """

    def __init__(self, dim: int, ff_dim: int, *, dropout: float, attention_output: bool = True) -> None:
        super().__init__()
        self.attention_output = attention_output
        num_mod = 6 if attention_output else 2
        self.table = nn.Parameter(torch.randn(num_mod, dim) / math.sqrt(dim))
        self.norm_attn = nn.LayerNorm(dim, elementwise_affine=False, eps=1e-6)
        self.qkv = nn.Linear(dim, (3 if attention_output else 2) * dim)
        if attention_output:
            self.out = nn.Linear(dim, dim)
            self.norm_ff = nn.LayerNorm(dim, elementwise_affine=False, eps=1e-6)
            self.ff = FeedForward(dim, ff_dim, dropout=dropout)

    def _modulation(self, mod: Tensor) -> tuple[Tensor, ...]:
        return (mod[:, : self.table.shape[0]] + self.table).unbind(dim=1)

    def qkv_projection(self, h: Tensor, mod: Tensor) -> tuple[Tensor | None, Tensor, Tensor]:
        """(queries or None for a keys/values-only stream, keys, values), each (B, S, D)."""
        shift, scale = self._modulation(mod)[:2]
        projected = self.qkv(modulate(self.norm_attn(h), shift, scale))
        if not self.attention_output:
            return (None, *projected.chunk(2, dim=-1))
        return tuple(projected.chunk(3, dim=-1))

    def residual_update(self, h: Tensor, attended: Tensor, mod: Tensor) -> Tensor:
        _, _, gate_attn, shift_ff, scale_ff, gate_ff = self._modulation(mod)
        h = h + gate_attn[:, None] * self.out(attended)
        return h + gate_ff[:, None] * self.ff(modulate(self.norm_ff(h), shift_ff, scale_ff))


class MultimodalBlock(nn.Module):
    """MM-DiT block: motion and text streams with separate weights, one softmax over both.

    The last block of the first half is built with ``text_output=False``: the text tokens are dropped
    after it, so only their keys and values are computed.
    """

    def __init__(self, dim: int, ff_dim: int, *, num_heads: int, dropout: float, text_output: bool = True) -> None:
        super().__init__()
        self.num_heads = num_heads
        self.dropout = dropout
        self.motion = StreamLayer(dim, ff_dim, dropout=dropout)
        self.text = StreamLayer(dim, ff_dim, dropout=dropout, attention_output=text_output)

    def forward(
        self, motion: Tensor, text: Tensor, *, motion_mask: Tensor, text_mask: Tensor, mod: Tensor
    ) -> tuple[Tensor, Tensor | None]:
        """motion (B, S, D) and text (B, L, D) tokens with key masks; returns the updated streams."""
        qm, km, vm = self.motion.qkv_projection(motion, mod)
        qt, kt, vt = self.text.qkv_projection(text, mod)
        seq = motion.shape[1]
        attended = joint_attention(
            qm if qt is None else torch.cat([qm, qt], dim=1),
            torch.cat([km, kt], dim=1),
            torch.cat([vm, vt], dim=1),
            key_mask=torch.cat([motion_mask, text_mask], dim=1),
            num_heads=self.num_heads,
            dropout_p=self.dropout if self.training else 0.0,
        )
        motion = self.motion.residual_update(motion, attended[:, :seq], mod)
        if qt is None:
            return motion, None
        return motion, self.text.residual_update(text, attended[:, seq:], mod)


class RefinementBlock(nn.Module):
    """Motion-centric block: self-attention over [global, shape token, motion tokens] only."""

    def __init__(self, dim: int, ff_dim: int, *, num_heads: int, dropout: float) -> None:
        super().__init__()
        self.num_heads = num_heads
        self.dropout = dropout
        self.stream = StreamLayer(dim, ff_dim, dropout=dropout)

    def forward(self, h: Tensor, *, key_mask: Tensor, mod: Tensor) -> Tensor:
        q, k, v = self.stream.qkv_projection(h, mod)
        attended = joint_attention(
            q,
            k,
            v,
            key_mask=key_mask,
            num_heads=self.num_heads,
            dropout_p=self.dropout if self.training else 0.0,
        )
        return self.stream.residual_update(h, attended, mod)
