"""Long clips from overlapping windows: where each window starts, how its first frames are pinned to the
window before (inpainting, eased out over a cross-fade), and the fraction of a request done.

A window is at most `MAX_WINDOW_FRAMES` long, as the model was trained; `Odoriko.generate` and
`estimate` cover a longer request with windows that share their first frames with the one before.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from torch import Tensor

from odoriko_core.model.outputs import DenoiserOutput
from odoriko_core.motion import MAX_WINDOW_FRAMES

__all__ = [
    "SEAM_BLEND",
    "WINDOW_OVERLAP",
    "Inpainted",
    "estimation_window_starts",
    "seam_weights",
    "window_progress",
    "window_seams",
    "window_starts",
]

WINDOW_OVERLAP = 40
"""Frames a generation window shares with the previous one (inpainted from it)."""
SEAM_BLEND = 20
"""The last this many frames of an overlap hand over from the previous window to the new one gradually
(the pinned x̂0 eased out), so the new window need not jump to meet a pose it did not choose."""


def window_starts(num_frames: int, *, window: int = MAX_WINDOW_FRAMES, overlap: int = WINDOW_OVERLAP) -> list[int]:
    """Starts of `window`-frame windows covering `num_frames`, consecutive windows sharing `overlap` frames."""
    if num_frames <= window:
        return [0]
    starts = list(range(0, num_frames - window, window - overlap))
    return [*starts, num_frames - window] if starts[-1] != num_frames - window else starts


def window_seams(num_frames: int) -> list[int]:
    """The frames where each window of a `num_frames` request stops being pinned to the one before: where
    a seam, if any, shows."""
    starts = window_starts(num_frames)
    return [start + MAX_WINDOW_FRAMES for start in starts[:-1]]


def estimation_window_starts(num_frames: int, *, window: int) -> list[int]:
    """Where `Odoriko.estimate` starts its `window`-frame windows: each shares a quarter of a window with the
    one before, which it is inpainted from."""
    return window_starts(num_frames, window=window, overlap=window // 4)


def window_progress(
    progress: Callable[[float], None] | None, window: int, windows: int
) -> Callable[[int, int], None] | None:
    """Turn a sampler's per-step report within one window into the fraction of the whole request done."""
    if progress is None:
        return None
    return lambda done, total: progress((window + done / total) / windows)


def seam_weights(known: int, *, blend: int) -> Tensor:
    """(known,) how firmly each known frame of an overlap is pinned: 1, then eased to 0 over the last
    `blend` frames (smoothstep), so that the seam is a cross-fade instead of a cut."""
    weight = torch.ones(known)
    blend = min(blend, known)
    if blend:
        x = (torch.arange(blend, dtype=torch.float32) + 1) / (blend + 1)
        weight[known - blend :] = 1 - x * x * (3 - 2 * x)
    return weight


class Inpainted:
    """A denoiser whose x̂0 is pinned to known frames at the start of the window, each by its weight."""

    def __init__(self, denoiser: Callable[[Tensor, Tensor], DenoiserOutput], known: Tensor, weight: Tensor) -> None:
        self.denoiser, self.known, self.weight = denoiser, known, weight

    def __call__(self, x_t: Tensor, timesteps: Tensor) -> DenoiserOutput:
        out = self.denoiser(x_t, timesteps)
        x0 = out.x0.clone()
        frames = self.known.shape[1]
        weight = self.weight.to(x0)[None, :, None]
        x0[:, :frames] = weight * self.known.to(x0) + (1 - weight) * x0[:, :frames]
        return DenoiserOutput(x0=x0, gender_logits=out.gender_logits, betas=out.betas)
