"""Both networks' losses in one module, so that DDP sees one forward and one backward: the x0 loss at
random timesteps, the paired-shape and foot terms, and the shape heads' readout at pure noise."""

from __future__ import annotations

from pathlib import Path

import torch
from torch import Tensor, nn

from odoriko_core.body import BodyModel
from odoriko_core.diffusion.objective import diffusion_loss, foot_step_loss, paired_difference_loss, shape_loss
from odoriko_core.diffusion.schedule import CosineSchedule
from odoriko_core.model.inputs import Gender
from odoriko_core.model.odoriko import OdorikoModel
from odoriko_core.motion import MotionStats
from odoriko_core.motion.feature_kinematics import RestJointBasis
from odoriko_core.training.batching import Batch
from odoriko_core.training.config import LOW_NOISE_TIMESTEPS

__all__ = ["TrainingObjective", "foot_skeletons"]


class TrainingObjective(nn.Module):
    """Both networks' losses in one forward, so DDP sees one module and one backward."""

    def __init__(
        self,
        model: OdorikoModel,
        schedule: CosineSchedule,
        *,
        shape_loss_weight: float,
        velocity_loss_weight: float,
        speed_loss_weight: float = 0.0,
        music_high_noise_probability: float = 0.0,
        low_noise_probability: float = 0.0,
        paired_shape_weight: float = 0.0,
        foot_step_loss_weight: float = 0.0,
        foot_skeletons: RestJointBasis | None = None,
        generation_stats: MotionStats | None = None,
    ) -> None:
        """`foot_skeletons` (on the batches' device) and `generation_stats` (to read raw features off the
        normalised ones) are needed when `foot_step_loss_weight` > 0."""
        super().__init__()
        if foot_step_loss_weight > 0 and (foot_skeletons is None or generation_stats is None):
            raise ValueError("the foot term needs the bodies' rest joints and the generation statistics")
        for name, probability in (
            ("music_high_noise_probability", music_high_noise_probability),
            ("low_noise_probability", low_noise_probability),
        ):
            if not 0.0 <= probability <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {probability}")
        self.model = model
        self.schedule = schedule
        self.shape_loss_weight = shape_loss_weight
        self.velocity_loss_weight = velocity_loss_weight
        self.speed_loss_weight = speed_loss_weight
        self.music_high_noise_probability = music_high_noise_probability
        self.low_noise_probability = low_noise_probability
        self.paired_shape_weight = paired_shape_weight
        self.foot_step_loss_weight = foot_step_loss_weight
        self.foot_skeletons = foot_skeletons
        self.generation_stats = generation_stats

    def _timesteps(self, batch: Batch, generator: torch.Generator) -> Tensor:
        """Uniform timesteps, except that music samples move to the upper half, and then any sample to the
        lowest levels, with the set probabilities."""
        size, total = batch.x0.shape[0], self.schedule.num_train_timesteps
        timesteps = self.schedule.sample_timesteps(size, generator=generator)
        if self.music_high_noise_probability > 0:  # no extra draws otherwise: earlier runs replay exactly
            high = torch.randint(total // 2, total, (size,), generator=generator)
            chosen = batch.conditions.has_music.cpu() & (
                torch.rand(size, generator=generator) < self.music_high_noise_probability
            )
            timesteps = torch.where(chosen, high, timesteps)
        if self.low_noise_probability > 0:
            low = torch.randint(0, LOW_NOISE_TIMESTEPS, (size,), generator=generator)
            chosen = torch.rand(size, generator=generator) < self.low_noise_probability
            timesteps = torch.where(chosen, low, timesteps)
        return timesteps.to(batch.x0.device)

    def _loss(
        self, network: nn.Module, batch: Batch, generator: torch.Generator, *, feet: bool = False
    ) -> dict[str, Tensor]:
        """The x0 loss at random timesteps (shape heads unsupervised here: see `_shape_readout`), with the
        foot term when `feet` (generation batches: their features are the 136-d ones the stats describe)."""
        timesteps = self._timesteps(batch, generator)
        noise = torch.randn(batch.x0.shape, generator=generator).to(batch.x0.device)
        if batch.paired:  # a clip and its partner share the noise and the timestep
            half = batch.x0.shape[0] // 2
            timesteps = torch.cat((timesteps[:half], timesteps[:half]))
            noise = torch.cat((noise[:half], noise[:half]))
        x_t = self.schedule.q_sample(batch.x0, timesteps, noise=noise)
        prediction = network(
            x_t, timesteps, conditions=batch.conditions, shape=batch.shape, frame_mask=batch.frame_mask
        )
        terms = diffusion_loss(
            prediction,
            x0=batch.x0,
            frame_mask=batch.frame_mask,
            shape=batch.shape,
            lambda_betas=0,
            lambda_gender=0,
            lambda_velocity=self.velocity_loss_weight,
            lambda_speed=self.speed_loss_weight,
        )
        if batch.paired:
            terms["paired"] = paired_difference_loss(prediction.x0, batch.x0, batch.frame_mask)
            terms["total"] = terms["total"] + self.paired_shape_weight * terms["paired"]
        if feet and self.foot_step_loss_weight > 0:
            rest_joints = self.foot_skeletons(batch.shape.gender, batch.shape.betas)
            terms["feet"] = foot_step_loss(
                self.generation_stats.denormalize(prediction.x0.float()),
                self.generation_stats.denormalize(batch.x0.float()),
                rest_joints,
                batch.frame_mask,
            ).mean()
            terms["total"] = terms["total"] + self.foot_step_loss_weight * terms["feet"]
        return terms

    def _shape_readout(self, batch: Batch, generator: torch.Generator) -> dict[str, Tensor]:
        """Shape losses at the sampler's first step: t = T−1 on pure noise, so the estimate can rest on the
        keypoints only. At smaller t, x_t keeps enough of the true motion (whose root height and gait
        follow the body) for the heads to read the shape off it, which no sample offers at inference."""
        size = batch.x0.shape[0]
        noise = torch.randn(batch.x0.shape, generator=generator).to(batch.x0.device)
        last = torch.full((size,), self.schedule.num_train_timesteps - 1, device=batch.x0.device)
        prediction = self.model.estimator(
            noise, last, conditions=batch.conditions, shape=batch.shape, frame_mask=batch.frame_mask
        )
        weight = self.shape_loss_weight
        return shape_loss(prediction, shape=batch.shape, lambda_betas=weight, lambda_gender=weight)

    def forward(
        self, generation: Batch | None, estimation: Batch | None, generator: torch.Generator
    ) -> dict[str, Tensor]:
        terms: dict[str, Tensor] = {}
        total = torch.zeros((), device=next(self.model.parameters()).device)
        if generation is not None:
            loss = self._loss(self.model.generator, generation, generator, feet=True)
            terms.update(
                generation=loss["diffusion"], generation_velocity=loss["velocity"], generation_speed=loss["speed"]
            )
            for name in ("paired", "feet"):
                if name in loss:
                    terms[f"generation_{name}"] = loss[name]
            total = total + loss["total"]
        if estimation is not None:
            loss = self._loss(self.model.estimator, estimation, generator)
            readout = self._shape_readout(estimation, generator)
            terms.update(estimation=loss["diffusion"], betas=readout["betas"], gender=readout["gender"])
            total = total + loss["total"] + readout["total"]
        terms["total"] = total
        return terms


def foot_skeletons(smpl_dir: Path | None) -> RestJointBasis:
    genders = sorted(Gender, key=int)
    return RestJointBasis.of([BodyModel.load(gender.name.lower(), smpl_dir=smpl_dir) for gender in genders])
