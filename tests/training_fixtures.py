"""Tiny training data and models shared by the training tests and their subprocesses."""

from __future__ import annotations

import numpy as np
from conftest import smooth_turning_clip

from odoriko_core.body import Shape
from odoriko_core.data.sample import DatasetSample
from odoriko_core.model.config import EstimatorConfig, OdorikoConfig, SAMTConfig
from odoriko_core.training import TrainConfig

TINY_MODEL = OdorikoConfig(
    generator=SAMTConfig(latent_dim=32, ff_dim=64, num_heads=2, num_multimodal_blocks=1, num_refinement_blocks=1),
    estimator=EstimatorConfig(latent_dim=32, ff_dim=64, num_heads=2, num_blocks=1),
)
TINY_TRAINING = TrainConfig(steps=6, batch_size=4, estimation_batch_size=2, log_every=1, save_every=1, seed=3)


def tiny_samples() -> list[DatasetSample]:
    """Text samples on two bodies, each with projected-looking keypoints so the estimator trains too."""
    rng = np.random.default_rng(0)
    samples = []
    for index in range(6):
        gender = ("female", "male")[index % 2]
        clip = smooth_turning_clip(
            frames=30 + 5 * index, seed=index, shape=Shape(gender=gender, betas=rng.uniform(-2, 2, 10))
        )
        keypoints = np.concatenate(
            [rng.uniform(100, 900, (clip.num_frames, 18, 2)), np.full((clip.num_frames, 18, 1), 0.9)], axis=-1
        )
        samples.append(
            DatasetSample(
                clip=clip,
                task="t2m",
                source=f"tiny/{index}",
                captions=[f"a person does move {index}", "someone moves"],
                keypoints_2d=keypoints,
                camera_rotation=np.eye(3),
            )
        )
    return samples
