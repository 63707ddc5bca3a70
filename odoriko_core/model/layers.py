"""Small layers shared by the generator and the estimator: embeddings, adapters, adaLN, motion in/out."""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

__all__ = [
    "AdaLNSingle",
    "FeedForward",
    "MLPAdapter",
    "MotionEmbedding",
    "MotionHead",
    "TimestepEmbedder",
    "masked_mean",
    "modulate",
    "sinusoidal_embedding",
]


def sinusoidal_embedding(positions: Tensor, dim: int) -> Tensor:
    """Transformer sinusoids (sin on even, cos on odd channels, as in MDM) for integer positions (N,)."""
    if dim % 2:
        raise ValueError(f"sinusoidal embedding needs an even dim, got {dim}")
    freqs = torch.exp(torch.arange(0, dim, 2, dtype=torch.float32, device=positions.device) * (-math.log(1e4) / dim))
    angles = positions.to(torch.float32)[:, None] * freqs[None]
    return torch.stack([angles.sin(), angles.cos()], dim=-1).flatten(1)


def masked_mean(x: Tensor, mask: Tensor) -> Tensor:
    """Mean of (B, T, C) over valid frames (B, T); padding never leaks into a pooled feature."""
    weights = mask.to(x.dtype)[..., None]
    total = torch.where(mask[..., None], x, 0.0).sum(dim=1)
    return total / weights.sum(dim=1).clamp_min(1.0)


def modulate(x: Tensor, shift: Tensor, scale: Tensor) -> Tensor:
    """adaLN: per-sample affine (B, D) applied to every token of (B, S, D)."""
    return x * (1.0 + scale[:, None]) + shift[:, None]


class MLPAdapter(nn.Sequential):
    """Linear–SiLU–Linear projection of modality features into the latent space."""

    def __init__(self, in_dim: int, out_dim: int) -> None:
        super().__init__(nn.Linear(in_dim, out_dim), nn.SiLU(), nn.Linear(out_dim, out_dim))


class FeedForward(nn.Sequential):
    """Linear–SiLU–Linear. SiLU rather than GELU: as good in diffusion transformers, and 2–3× cheaper
    than GELU on the AVX2 CPUs the demo runs on."""

    def __init__(self, dim: int, hidden_dim: int, *, dropout: float) -> None:
        super().__init__(nn.Linear(dim, hidden_dim), nn.SiLU(), nn.Dropout(dropout), nn.Linear(hidden_dim, dim))


class TimestepEmbedder(nn.Module):
    """MDM's timestep embedding: the sinusoid of t through a two-layer MLP."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.dim = dim
        self.mlp = nn.Sequential(nn.Linear(dim, dim), nn.SiLU(), nn.Linear(dim, dim))

    def forward(self, timesteps: Tensor) -> Tensor:
        return self.mlp(sinusoidal_embedding(timesteps, self.dim).to(self.mlp[0].weight.dtype))


class AdaLNSingle(nn.Module):
    """One projection of the conditioning vector to 6 modulation vectors, shared by all blocks.

    PixArt-α's "adaLN-single": each block adds its own learned (6, D) table, so modulation costs 6·D
    parameters per block instead of DiT's 6·D² (which would nearly double the paper's 44M).
    """

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.proj = nn.Sequential(nn.SiLU(), nn.Linear(dim, 6 * dim))
        nn.init.normal_(self.proj[1].weight, std=0.02)
        nn.init.zeros_(self.proj[1].bias)

    def forward(self, cond: Tensor) -> Tensor:
        """(B, D) -> (B, 6, D): shift, scale, gate for attention, then for the feed-forward."""
        return self.proj(cond).unflatten(-1, (6, -1))


class MotionEmbedding(nn.Module):
    """Per-frame linear embedding of x_t plus absolute sinusoidal positions (MDM)."""

    def __init__(self, motion_dim: int, dim: int, *, max_frames: int) -> None:
        super().__init__()
        self.motion_dim = motion_dim
        self.max_frames = max_frames
        self.proj = nn.Linear(motion_dim, dim)
        self.register_buffer("positions", sinusoidal_embedding(torch.arange(max_frames), dim), persistent=False)

    def forward(self, x_t: Tensor) -> Tensor:
        frames = x_t.shape[1]
        if x_t.shape[-1] != self.motion_dim or frames > self.max_frames:
            raise ValueError(f"x_t must be (B, T<={self.max_frames}, {self.motion_dim}), got {tuple(x_t.shape)}")
        return self.proj(x_t) + self.positions[:frames]


class MotionHead(nn.Module):
    """Final norm and projection back to motion features; padded frames are exactly zero."""

    def __init__(self, dim: int, motion_dim: int) -> None:
        super().__init__()
        self.norm = nn.LayerNorm(dim)
        self.proj = nn.Linear(dim, motion_dim)

    def forward(self, tokens: Tensor, frame_mask: Tensor) -> Tensor:
        return torch.where(frame_mask[..., None], self.proj(self.norm(tokens)), 0.0)
