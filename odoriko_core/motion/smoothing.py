"""Temporal smoothing of motion features: a Gaussian along time, applied before decoding.

The demo model's samples carry frame-to-frame noise: its dances shake about twice as hard as the
corpus's and its estimates 2.4 times (mean joint acceleration, docs/training-notebook.md), and each shake adds
a spurious dip in joint speed, which is what a kinematic beat is. A Gaussian of σ frames keeps
exp(−2π²σ²/P²) of an oscillation of period P frames: at σ = 0.75, 6 % of a two-frame shake, 50 % of a
four-frame one, and 90 % of a beat-long bounce (a beat lasts 8–12 frames).

Smoothing the 136-d features rather than the decoded joints keeps the result a valid motion: decoding
re-orthonormalises each 6D rotation and integrates the smoothed velocities.
"""

from __future__ import annotations

import torch
from scipy.ndimage import gaussian_filter1d
from torch import Tensor

from odoriko_core.checks import check_number

__all__ = ["check_smoothing", "smooth_features"]


MAX_SMOOTHING = 10.0
"""Frames; a σ of half a second already blurs every motion into a drift, and the kernel's cost grows with it."""


def check_smoothing(sigma: float) -> float:
    """σ in frames as a float (numpy scalars too), if it is in [0, MAX_SMOOTHING]."""
    return check_number("smoothing", sigma, 0, MAX_SMOOTHING)


def smooth_features(features: Tensor, *, sigma: float) -> Tensor:
    """(..., T, D) features filtered along T by a Gaussian of `sigma` frames (0: unchanged). The edges
    repeat the first and last frame, so a clip's ends are not pulled towards zero."""
    check_smoothing(sigma)
    if features.ndim < 2:
        raise ValueError(f"features must be (..., T, D), got {tuple(features.shape)}")
    if sigma == 0:
        return features
    filtered = gaussian_filter1d(features.detach().cpu().numpy(), sigma, axis=-2, mode="nearest")
    return torch.from_numpy(filtered).to(features)
