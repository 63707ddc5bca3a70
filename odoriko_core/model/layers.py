"""Small layers shared by the generator and the estimator: embeddings, adapters, adaLN, motion in/out."""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

from odoriko_core.model.patches import patchify, unpatchify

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
    """Linear embedding of x_t, one token per k frames (`patches.py`), plus absolute sinusoidal positions.

    Positions count frames (token n sits at frame n·k), as in MDM at k = 1. At k > 1 each frame also
    brings its validity bit, so the last token of a clip knows where the clip ends inside it (zero
    features alone would read as a mean pose).
    """

    def __init__(self, motion_dim: int, dim: int, *, max_frames: int, frames_per_token: int = 1) -> None:
        super().__init__()
        self.motion_dim = motion_dim
        self.max_frames = max_frames
        self.frames_per_token = frames_per_token
        per_frame = motion_dim + (frames_per_token > 1)
        self.proj = nn.Linear(frames_per_token * per_frame, dim)
        starts = torch.arange(0, max_frames, frames_per_token)
        self.register_buffer("positions", sinusoidal_embedding(starts, dim), persistent=False)

    def forward(self, x_t: Tensor, frame_mask: Tensor) -> Tensor:
        """x_t (B, T, motion_dim), frame_mask (B, T) -> (B, ⌈T/k⌉, dim)."""
        frames = x_t.shape[1]
        if x_t.shape[-1] != self.motion_dim or frames > self.max_frames:
            raise ValueError(f"x_t must be (B, T<={self.max_frames}, {self.motion_dim}), got {tuple(x_t.shape)}")
        if self.frames_per_token > 1:
            x_t = torch.cat([x_t, frame_mask[..., None].to(x_t.dtype)], dim=-1)
        tokens = patchify(x_t, frame_mask, self.frames_per_token)
        return self.proj(tokens) + self.positions[: tokens.shape[1]]


class MotionHead(nn.Module):
    """Final norm and projection of each token back to its k frames of motion; padded frames are exactly zero."""

    def __init__(self, dim: int, motion_dim: int, *, frames_per_token: int = 1) -> None:
        super().__init__()
        self.frames_per_token = frames_per_token
        self.norm = nn.LayerNorm(dim)
        self.proj = nn.Linear(dim, frames_per_token * motion_dim)

    def forward(self, tokens: Tensor, frame_mask: Tensor) -> Tensor:
        """tokens (B, N, dim), frame_mask (B, T) -> (B, T, motion_dim)."""
        frames = unpatchify(self.proj(self.norm(tokens)), frame_mask.shape[1], self.frames_per_token)
        return torch.where(frame_mask[..., None], frames, 0.0)
