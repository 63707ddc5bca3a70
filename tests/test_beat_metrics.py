import numpy as np

from odoriko_core.evaluation.beats import beat_align_score, beat_hit_rate, kinematic_beats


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
