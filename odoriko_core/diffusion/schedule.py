"""The cosine noise schedule (Nichol & Dhariwal, 2021) with MDM's 50 training steps, and forward noising."""

from __future__ import annotations

import math

import torch
from torch import Tensor

__all__ = ["CosineSchedule", "cosine_betas"]


def cosine_betas(num_steps: int, *, offset: float = 0.008, max_beta: float = 0.999) -> Tensor:
    """β_t = min(1 − ᾱ(t+1)/ᾱ(t), max_beta) with ᾱ(t) = cos²((t/T + s)/(1 + s) · π/2), in float64.

    The clip at ``max_beta`` only bites at the last step, where ᾱ(T) = 0; it keeps x_T marginally
    informative (ᾱ_{T−1} ≈ 1e−6 for T = 50) instead of dividing by zero.
    """
    if num_steps < 1:
        raise ValueError(f"num_steps must be positive, got {num_steps}")

    def alpha_bar(step: int) -> float:
        return math.cos((step / num_steps + offset) / (1.0 + offset) * math.pi / 2.0) ** 2

    betas = [min(1.0 - alpha_bar(i + 1) / alpha_bar(i), max_beta) for i in range(num_steps)]
    return torch.tensor(betas, dtype=torch.float64)


NUM_TRAIN_TIMESTEPS = 50
"""The paper's 50 diffusion steps: every schedule, sampler and guidance interval counts in these."""


class CosineSchedule:
    """Discrete variance-preserving schedule; timestep ``t`` ∈ {0, …, T−1} indexes ``alphas_cumprod``.

    The same integer ``t`` is what the denoiser sees during training and what diffusers' schedulers
    hand it during sampling (both built from :attr:`betas`), so training and inference agree.
    """

    def __init__(self, *, num_train_timesteps: int = NUM_TRAIN_TIMESTEPS) -> None:
        self.num_train_timesteps = num_train_timesteps
        self.betas = cosine_betas(num_train_timesteps)
        self.alphas_cumprod = torch.cumprod(1.0 - self.betas, dim=0)

    def sample_timesteps(
        self, batch_size: int, *, generator: torch.Generator | None = None, device: torch.device | str = "cpu"
    ) -> Tensor:
        """t ~ U{0, …, T−1}, one per sample (the DDPM training distribution)."""
        return torch.randint(0, self.num_train_timesteps, (batch_size,), generator=generator, device=device)

    def q_sample(self, x0: Tensor, timesteps: Tensor, *, noise: Tensor) -> Tensor:
        """x_t = √ᾱ_t x0 + √(1 − ᾱ_t) ε for per-sample timesteps (B,) broadcast over the other dims."""
        if timesteps.shape != x0.shape[:1]:
            raise ValueError(f"timesteps must have shape ({x0.shape[0]},), got {tuple(timesteps.shape)}")
        abar = self.alphas_cumprod.to(x0.device)[timesteps].to(x0.dtype)
        abar = abar.reshape(-1, *([1] * (x0.dim() - 1)))
        return abar.sqrt() * x0 + (1.0 - abar).sqrt() * noise
