"""Reverse-diffusion samplers on x0 prediction: UniPC (the paper's default) and DDIM, via diffusers.

Both schedulers are built from our cosine schedule (``trained_betas``, 50 training steps,
``prediction_type="sample"``). Settings chosen for a 50-step schedule:

- ``timestep_spacing="trailing"`` for both: the first step is t = 49, where x_T ~ N(0, I) is the
  training marginal (ᾱ_49 ≈ 1e−6), and both samplers visit the same timesteps (49, 47, …, 1 at 25
  steps). diffusers' DDIM default ("leading") would start at t = 48 (ᾱ ≈ 1e−3).
- DDIM: ``clip_sample=False`` (motion features are not in [−1, 1]), η = 0, and the step count must
  divide 50, because diffusers' DDIM steps from t to t − 50 // steps whatever the spacing; any other
  count would silently skip or repeat noise levels.
- UniPC: ``solver_order=2`` (bh2), the setting UniPC's authors recommend for guided sampling;
  ``final_sigmas_type="zero"``, so the last update lands on a clean x0.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import torch
from diffusers import DDIMScheduler, UniPCMultistepScheduler
from diffusers.schedulers.scheduling_utils import SchedulerMixin
from torch import Tensor

from odoriko_core.diffusion.schedule import CosineSchedule
from odoriko_core.model.outputs import DenoiserOutput

__all__ = ["Denoiser", "SampleResult", "SamplerName", "make_scheduler", "sample"]

SamplerName = Literal["unipc", "ddim"]
Denoiser = Callable[[Tensor, Tensor], DenoiserOutput]
"""``denoiser(x_t (B, T, D), timesteps (B,) long) -> DenoiserOutput`` predicting x0."""


@dataclass(frozen=True)
class SampleResult:
    """Final x0 and, when the denoiser has shape heads, their estimate at the first step.

    The first step sees x_T, pure noise (ᾱ ≈ 1e−6), so its shape estimate rests on the conditions (the
    keypoints) alone, which is how training supervises the heads. Later steps see a partly denoised motion
    that already carries a body's kinematics, and averaging them in (the paper's trajectory mean) lets
    the heads echo the motion prior instead of the keypoints; see docs/training-notebook.md.
    """

    x0: Tensor
    """(B, T, D)."""
    male_prob: Tensor | None = None
    """(B,) softmax(gender_logits)[:, MALE] at the first step."""
    betas: Tensor | None = None
    """(B, num_betas) the predicted β at the first step."""


def make_scheduler(name: SamplerName, *, schedule: CosineSchedule) -> SchedulerMixin:
    """A fresh diffusers scheduler (they are stateful, so one per sampling call)."""
    common = {
        "num_train_timesteps": schedule.num_train_timesteps,
        "trained_betas": schedule.betas.tolist(),
        "prediction_type": "sample",
        "timestep_spacing": "trailing",
    }
    if name == "unipc":
        return UniPCMultistepScheduler(**common, solver_order=2, solver_type="bh2", final_sigmas_type="zero")
    if name == "ddim":
        return DDIMScheduler(**common, clip_sample=False, set_alpha_to_one=True)
    raise ValueError(f"unknown sampler {name!r}; expected 'unipc' or 'ddim'")


def _check_steps(name: SamplerName, steps: int, num_train_timesteps: int) -> None:
    if not 1 <= steps <= num_train_timesteps:
        raise ValueError(f"steps must be in [1, {num_train_timesteps}], got {steps}")
    if name == "ddim" and num_train_timesteps % steps:
        raise ValueError(f"DDIM needs a step count that divides {num_train_timesteps}, got {steps}")


@torch.no_grad()
def sample(
    denoiser: Denoiser,
    shape: tuple[int, int, int],
    *,
    steps: int = 25,
    sampler: SamplerName = "unipc",
    schedule: CosineSchedule | None = None,
    generator: torch.Generator | None = None,
    noise: Tensor | None = None,
    on_step: Callable[[int, int], None] | None = None,
) -> SampleResult:
    """Integrate the reverse process from x_T to x0.

    Give exactly one of ``generator`` (x_T drawn from it, on its device) or ``noise``; ``noise`` may
    have batch size 1 and is then shared by every sample, which is how several bodies get the same
    initial noise. ``on_step(done, total)`` runs after every step (progress bars; raising in it stops
    sampling, which is how a caller cancels). Deterministic: the only randomness is x_T, so a seed fixes
    the output bitwise.
    """
    if (generator is None) == (noise is None):
        raise ValueError("give exactly one of generator or noise")
    schedule = schedule or CosineSchedule()
    _check_steps(sampler, steps, schedule.num_train_timesteps)
    if noise is None:
        x = torch.randn(shape, generator=generator, device=generator.device, dtype=torch.float32)
    else:
        if noise.shape[1:] != shape[1:] or noise.shape[0] not in (1, shape[0]):
            raise ValueError(f"noise of shape {tuple(noise.shape)} does not fit {shape}")
        x = noise.to(torch.float32).expand(shape).clone()

    scheduler = make_scheduler(sampler, schedule=schedule)
    with warnings.catch_warnings():
        # diffusers' UniPC calls np.array on a torch tensor, which NumPy 2 flags; harmless here.
        warnings.filterwarnings("ignore", message="__array__ implementation", category=DeprecationWarning)
        scheduler.set_timesteps(steps, device=x.device)
    male_prob: Tensor | None = None
    betas: Tensor | None = None
    for index, t in enumerate(scheduler.timesteps):
        out = denoiser(x, t.expand(shape[0]))
        if index == 0 and out.gender_logits is not None and out.betas is not None:
            male_prob, betas = out.gender_logits.float().softmax(dim=-1)[:, 1], out.betas.float()
        x = scheduler.step(out.x0.to(x.dtype), t, x).prev_sample
        if on_step is not None:
            on_step(index + 1, len(scheduler.timesteps))
    return SampleResult(x0=x, male_prob=male_prob, betas=betas)
