"""How a tab asks the model for motion under a condition: the initial noise of each body, and the one
`generate` call that full results and drafts share."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

import torch

from odoriko_core.body import Shape
from odoriko_core.motion import MOTION_DIM, MotionClip
from odoriko_core.pipeline import Odoriko
from studio.lineup import BodyState
from studio.panels.condition_panel import ConditionSpec


def noise_for(spec: ConditionSpec, bodies: Sequence[BodyState]) -> torch.Tensor:
    """The initial noise: one shared row when locked (what `generate` draws from the seed), else a row per
    body from its own seed, so regenerating one body alone reproduces its motion in the batch."""

    def row(seed: int) -> torch.Tensor:
        return torch.randn(1, spec.num_frames, MOTION_DIM, generator=torch.Generator().manual_seed(seed))

    if spec.lock_noise:
        return row(spec.seed)
    return torch.cat([row(spec.seed + 1 + body.noise_seed) for body in bodies])


def sample(
    model: Odoriko,
    spec: ConditionSpec,
    shapes: Sequence[Shape],
    noise: torch.Tensor,
    *,
    steps: int | None = None,
    progress: Callable[[float], None] | None = None,
) -> list[MotionClip]:
    """One clip per shape under `spec` (at `steps` instead of the spec's own, for a draft); a dance's clips
    carry the song's name in their metadata, for the export."""
    clips = model.generate(
        text=spec.text,
        music=spec.music.encoded if spec.music else None,
        shapes=list(shapes),
        num_frames=spec.num_frames,
        steps=spec.steps if steps is None else steps,
        guidance=spec.guidance,
        guidance_min_timestep=spec.guidance_min_timestep,
        shape_guidance=spec.shape_guidance,
        sampler=spec.sampler,
        seed=spec.seed,
        noise=noise,
        lock_noise=spec.lock_noise,
        smoothing=spec.smoothing,
        raw=spec.raw,
        progress=progress,
    )
    if spec.music is None:
        return clips
    return [replace(clip, metadata={**clip.metadata, "music": spec.music.name}) for clip in clips]
