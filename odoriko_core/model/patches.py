"""Temporal patch tokens (DiT's patchify along time): k consecutive frames become one token.

Attention over T frames costs T²; over ⌈T/k⌉ tokens it costs T²/k², and every linear layer of the
trunk runs k times fewer rows. The model's inputs and outputs stay per frame, so the diffusion
objective, the masks, inpainting and the decoder never see a token. Clip lengths need not divide by
k: the last token is padded with zero frames, and a token is valid when any of its frames is.

Pure functions on tensors; k = 1 is the identity layout (one token per frame, the paper's).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

__all__ = ["num_tokens", "patchify", "token_mask", "unpatchify"]


def num_tokens(frames: int, frames_per_token: int) -> int:
    """⌈frames / k⌉."""
    return -(-frames // frames_per_token)


def patchify(features: Tensor, frame_mask: Tensor, frames_per_token: int) -> Tensor:
    """(B, T, C) per-frame features -> (B, ⌈T/k⌉, k·C) tokens, frame-major within a token.

    Padded frames are zeroed first, so whatever a caller leaves in the padding cannot reach a token.
    """
    if features.shape[:2] != frame_mask.shape:
        raise ValueError(f"features {tuple(features.shape)} are not aligned to the mask {tuple(frame_mask.shape)}")
    batch, frames, channels = features.shape
    features = torch.where(frame_mask[..., None], features, 0.0)
    pad = num_tokens(frames, frames_per_token) * frames_per_token - frames
    if pad:
        features = F.pad(features, (0, 0, 0, pad))
    return features.reshape(batch, -1, frames_per_token * channels)


def unpatchify(tokens: Tensor, frames: int, frames_per_token: int) -> Tensor:
    """(B, N, k·C) -> (B, T, C): the inverse of :func:`patchify` on valid frames, cropped to T."""
    batch, count, width = tokens.shape
    if width % frames_per_token or count != num_tokens(frames, frames_per_token):
        raise ValueError(f"{count} tokens of width {width} cannot hold {frames} frames at k = {frames_per_token}")
    return tokens.reshape(batch, count * frames_per_token, width // frames_per_token)[:, :frames]


def token_mask(frame_mask: Tensor, frames_per_token: int) -> Tensor:
    """(B, T) bool -> (B, ⌈T/k⌉) bool: a token is valid when any of its frames is."""
    return patchify(frame_mask[..., None].to(torch.uint8), frame_mask, frames_per_token).any(dim=-1)
