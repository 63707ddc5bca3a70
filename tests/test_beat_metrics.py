import numpy as np
import pytest

from odoriko_core.motion.beats import beat_align_score, beat_hit_rate, kinematic_beats, paired_margin


def bouncing_joints(period: int, frames: int = 200) -> np.ndarray:
    """Joints that pause every `period` frames (speed zero at multiples of it)."""
    time = np.arange(frames)
    height = 0.1 * (1 - np.cos(2 * np.pi * time / period))
    joints = np.zeros((frames, 22, 3))
    joints[..., 2] = height[:, None] * np.linspace(0.5, 1.5, 22)[None]
    return joints


def test_kinematic_beats_find_the_pauses() -> None:
    beats = kinematic_beats(bouncing_joints(20))
    # Speed is lowest at the top and bottom of each bounce: every half period.
    distance_to_pause = np.abs(beats[:, None] - np.arange(0, 201, 10)[None]).min(axis=1)
    assert np.all(distance_to_pause <= 1) and len(beats) >= 15


def test_hit_rate_and_bas_prefer_aligned_beats() -> None:
    music = np.arange(0, 200, 10)
    aligned = kinematic_beats(bouncing_joints(20))
    shifted = aligned + 5
    assert beat_hit_rate(aligned, music) > 0.9 > beat_hit_rate(shifted, music) + 0.5
    assert beat_align_score(aligned, music) > 0.9 > beat_align_score(shifted, music) + 0.4
    assert beat_hit_rate(np.array([]), music) == 0.0


def test_paired_margin_golden_values() -> None:
    # Differences 0.1, 0.3, 0.2, 0.0: mean 0.15, sample std 0.1291, SE 0.0645.
    margin, error = paired_margin(np.array([0.6, 0.8, 0.5, 0.4]), np.array([0.5, 0.5, 0.3, 0.4]))
    assert margin == pytest.approx(0.15)
    assert error == pytest.approx(0.0645497, abs=1e-6)


def test_paired_margin_ignores_what_the_dances_share() -> None:
    # A constant lift over dances whose rates differ widely has no spread: the pairing sees only the lift.
    rates = np.linspace(0.2, 0.9, 8)
    margin, error = paired_margin(rates + 0.05, rates)
    assert margin == pytest.approx(0.05) and error == pytest.approx(0.0, abs=1e-12)


def test_paired_margin_refuses_unpaired_input() -> None:
    with pytest.raises(ValueError, match="one shape"):
        paired_margin(np.zeros(4), np.zeros(5))
    with pytest.raises(ValueError, match="N >= 2"):
        paired_margin(np.zeros(1), np.zeros(1))
