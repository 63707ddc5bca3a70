"""Condition embedding: frozen-encoder features -> text tokens, one global vector, per-frame additions.

Implements the paper's conditioning paths (Sec. 3.3): text tokens join the joint attention; music and
keypoints go through MLP adapters and are added to the motion tokens; the global vector is the
projected sentence embedding plus the projected temporal means of the frame-aligned features. Dropped
samples (CFG) get the learnable null condition ∅ instead: one valid null text token, a null global
vector and a null per-frame vector — the same ∅ whatever modalities the sample had.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor, nn

from odoriko_core.model.config import SAMTConfig
from odoriko_core.model.inputs import ConditionBatch
from odoriko_core.model.layers import MLPAdapter, masked_mean
from odoriko_core.model.patches import num_tokens, patchify, token_mask

__all__ = ["AlignedModality", "ConditionEmbedder", "EmbeddedConditions"]


class AlignedModality(nn.Module):
    """A frame-aligned modality: an MLP adapter over each token's k frames (the motion's patches), and
    temporal mean-pool -> linear for the global."""

    def __init__(self, feature_dim: int, dim: int, *, frames_per_token: int = 1) -> None:
        super().__init__()
        self.frames_per_token = frames_per_token
        self.adapter = MLPAdapter(frames_per_token * feature_dim, dim)
        self.pooled = nn.Linear(feature_dim, dim)

    def forward(self, features: Tensor, *, frame_mask: Tensor, present: Tensor) -> tuple[Tensor, Tensor]:
        """(B, T, F) features -> per-token (B, ⌈T/k⌉, D) and global (B, D), both zero where not present."""
        if features.shape[:2] != frame_mask.shape:
            raise ValueError(f"frame features {tuple(features.shape)} are not aligned to {tuple(frame_mask.shape)}")
        valid = frame_mask & present[:, None]
        features = torch.where(valid[..., None], features, 0.0)
        tokens_valid = token_mask(valid, self.frames_per_token)
        adapted = self.adapter(patchify(features, valid, self.frames_per_token))
        tokens = torch.where(tokens_valid[..., None], adapted, 0.0)
        pooled = torch.where(present[:, None], self.pooled(masked_mean(features, frame_mask)), 0.0)
        return tokens, pooled


@dataclass(frozen=True)
class EmbeddedConditions:
    """The condition in latent space, ready for the three places the SAMT reads it."""

    text: Tensor
    """(B, 1 + L, D): the null slot, then the projected text tokens."""
    text_mask: Tensor
    """(B, 1 + L) bool key mask: the null slot is valid exactly for dropped samples."""
    global_vector: Tensor
    """(B, D) added to the timestep embedding."""
    frames: Tensor
    """(B, ⌈T/k⌉, D) added to the motion tokens."""


class ConditionEmbedder(nn.Module):
    """Projects a :class:`ConditionBatch` into latent space, substituting ∅ for dropped samples."""

    def __init__(self, config: SAMTConfig) -> None:
        super().__init__()
        dim = config.latent_dim
        self.max_text_tokens = config.max_text_tokens
        self.frames_per_token = config.frames_per_token
        self.text_tokens = nn.Linear(config.text_token_dim, dim)
        self.text_global = nn.Linear(config.text_global_dim, dim)
        self.music = AlignedModality(config.music_dim, dim, frames_per_token=config.frames_per_token)
        self.keypoints = AlignedModality(config.keypoint_dim, dim, frames_per_token=config.frames_per_token)
        self.null_text = nn.Parameter(torch.randn(dim) * 0.02)
        self.null_global = nn.Parameter(torch.randn(dim) * 0.02)
        self.null_frame = nn.Parameter(torch.randn(dim) * 0.02)

    def forward(self, conditions: ConditionBatch, *, frame_mask: Tensor) -> EmbeddedConditions:
        batch, frames = frame_mask.shape
        dropped = conditions.dropped
        use = ~dropped
        dim = self.null_text.shape[0]
        global_vector = self.null_global.new_zeros(batch, dim)
        frame_vector = self.null_frame.new_zeros(batch, num_tokens(frames, self.frames_per_token), dim)

        text = self.null_text.expand(batch, 1, -1)
        text_mask = dropped[:, None]
        if conditions.text_tokens is not None:
            if conditions.text_tokens.shape[1] > self.max_text_tokens:
                raise ValueError(f"at most {self.max_text_tokens} text tokens, got {conditions.text_tokens.shape[1]}")
            valid = conditions.text_mask & (conditions.has_text & use)[:, None]
            tokens = self.text_tokens(torch.where(valid[..., None], conditions.text_tokens, 0.0))
            text = torch.cat([text.to(tokens.dtype), tokens], dim=1)
            text_mask = torch.cat([text_mask, valid], dim=1)
        if conditions.text_global is not None:
            present = conditions.has_text & use
            projected = self.text_global(torch.where(present[:, None], conditions.text_global, 0.0))
            global_vector = global_vector + torch.where(present[:, None], projected, 0.0)
        for features, present, module in (
            (conditions.music, conditions.has_music, self.music),
            (conditions.keypoints, conditions.has_keypoints, self.keypoints),
        ):
            if features is not None:
                per_frame, pooled = module(features, frame_mask=frame_mask, present=present & use)
                frame_vector = frame_vector + per_frame
                global_vector = global_vector + pooled

        return EmbeddedConditions(
            text=text,
            text_mask=text_mask,
            global_vector=torch.where(dropped[:, None], self.null_global, global_vector),
            frames=torch.where(dropped[:, None, None], self.null_frame, frame_vector),
        )
