"""Odoriko's diffusion set-up: cosine schedule, x0 objective, classifier-free guidance, samplers."""

from odoriko_core.diffusion.guidance import (
    ESTIMATION_GUIDANCE_SCALE,
    GENERATION_GUIDANCE_SCALE,
    TRAINING_DROP_PROBABILITY,
    GuidedDenoiser,
    condition_dropout,
)
from odoriko_core.diffusion.objective import diffusion_loss
from odoriko_core.diffusion.samplers import Denoiser, SampleResult, SamplerName, make_scheduler, sample
from odoriko_core.diffusion.schedule import CosineSchedule, cosine_betas

__all__ = [
    "ESTIMATION_GUIDANCE_SCALE",
    "GENERATION_GUIDANCE_SCALE",
    "TRAINING_DROP_PROBABILITY",
    "CosineSchedule",
    "Denoiser",
    "GuidedDenoiser",
    "SampleResult",
    "SamplerName",
    "condition_dropout",
    "cosine_betas",
    "diffusion_loss",
    "make_scheduler",
    "sample",
]
