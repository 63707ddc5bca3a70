import math

import numpy as np
import pytest
import torch
from training_fixtures import TINY_MODEL

from odoriko_core.motion import clip_joints
from odoriko_core.motion.biomechanics import mean_joint_acceleration
from odoriko_core.motion.smoothing import smooth_features
from odoriko_core.pipeline import Odoriko


def test_an_impulse_spreads_into_the_gaussian_weights() -> None:
    impulse = torch.zeros(21, 1, dtype=torch.float64)
    impulse[10] = 1.0
    smoothed = smooth_features(impulse, sigma=1.0)[:, 0]
    # exp(-k²/2) over k = -4…4, normalised: scipy's truncation at 4σ.
    total = 1 + 2 * sum(math.exp(-(k**2) / 2) for k in range(1, 5))
    assert smoothed[10].item() == pytest.approx(1 / total, abs=1e-12)  # 0.398943
    assert smoothed[11].item() == pytest.approx(math.exp(-0.5) / total, abs=1e-12)  # 0.241971
    assert smoothed[15].item() == 0.0 and smoothed.sum().item() == pytest.approx(1.0)


def test_smoothing_keeps_slow_motion_and_the_ends_in_place() -> None:
    frames = torch.arange(40, dtype=torch.float64)
    ramp = torch.stack((2.0 * frames - 3.0, torch.full_like(frames, 5.0)), dim=-1).expand(3, -1, -1)
    smoothed = smooth_features(ramp, sigma=1.5)
    assert smoothed.shape == ramp.shape
    assert torch.allclose(smoothed[:, 6:-6], ramp[:, 6:-6], atol=1e-12)  # a Gaussian keeps a line
    assert torch.allclose(smoothed[..., 1], ramp[..., 1])  # a held value is not pulled towards zero at the ends
    assert smooth_features(ramp, sigma=0) is ramp


@pytest.mark.parametrize("sigma", [-1.0, float("nan"), float("inf")])
def test_a_bad_sigma_is_refused(sigma: float) -> None:
    with pytest.raises(ValueError, match="smoothing"):
        smooth_features(torch.zeros(5, 2), sigma=sigma)


def test_generation_filters_the_jitter_and_records_it() -> None:
    model = Odoriko.untrained(TINY_MODEL)  # an untrained generator's output is all jitter
    raw, smoothed = (
        model.generate(text="a person walks", num_frames=40, steps=3, seed=1, smoothing=sigma)[0] for sigma in (0, 1)
    )
    jitter = [mean_joint_acceleration(clip_joints(clip, model.body("neutral")).numpy()) for clip in (raw, smoothed)]
    assert jitter[1] < 0.5 * jitter[0]
    assert (raw.metadata["smoothing"], smoothed.metadata["smoothing"]) == ("0", "1")
    assert np.isfinite(smoothed.body_pose).all()
    with pytest.raises(ValueError, match="smoothing"):
        model.generate(text="a person walks", num_frames=10, steps=1, smoothing=-0.5)


def test_estimation_filters_the_motion_but_not_the_shape() -> None:
    model = Odoriko.untrained(TINY_MODEL)
    keypoints = np.concatenate([np.random.default_rng(0).uniform(100, 900, (30, 18, 2)), np.ones((30, 18, 1))], -1)
    raw, smoothed = (model.estimate(keypoints=keypoints, steps=3, smoothing=sigma) for sigma in (0, 1))
    assert raw.shape == smoothed.shape and raw.male_probability == smoothed.male_probability
    jitter = [
        mean_joint_acceleration(clip_joints(result.clip, model.body(result.shape.gender)).numpy())
        for result in (raw, smoothed)
    ]
    assert jitter[1] < 0.5 * jitter[0] and smoothed.clip.metadata["smoothing"] == "1"
    with pytest.raises(ValueError, match="smoothing"):
        model.estimate(keypoints=keypoints, smoothing=float("nan"))
