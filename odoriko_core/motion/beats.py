"""Music-dance beat alignment: kinematic beats and how many of them land on music beats.

Kinematic beats are local minima of the mean joint speed (the pause at the end of an accent), the
definition Bailando and EDGE use for the Beat Align Score.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.signal import argrelextrema


def mean_joint_speed(joints: np.ndarray) -> np.ndarray:
    """(T − 1,) mean over joints of the distance each moves from frame t to t + 1 (joints (T, J, 3))."""
    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 3 or joints.shape[0] < 3:
        raise ValueError(f"joints must be (T >= 3, J, 3), got {joints.shape}")
    return np.linalg.norm(np.diff(joints, axis=0), axis=-1).mean(axis=1)


def kinematic_beats(joints: np.ndarray, *, smoothing: float = 1.0) -> np.ndarray:
    """Frames where the mean joint speed (joints (T, J, 3)) has a local minimum."""
    speed = gaussian_filter1d(mean_joint_speed(joints), smoothing)
    return argrelextrema(speed, np.less, order=2)[0] + 1


def beat_hit_rate(motion_beats: np.ndarray, music_beats: np.ndarray, *, tolerance: int = 2) -> float:
    """Fraction of motion beats within `tolerance` frames of some music beat."""
    motion_beats, music_beats = np.asarray(motion_beats), np.asarray(music_beats)
    if len(motion_beats) == 0 or len(music_beats) == 0:
        return 0.0
    distance = np.abs(motion_beats[:, None] - music_beats[None, :]).min(axis=1)
    return float(np.mean(distance <= tolerance))


def paired_margin(with_music: np.ndarray, without: np.ndarray) -> tuple[float, float]:
    """Mean and standard error of the per-dance difference `with_music − without` (each (N,), one value per
    dance, the same dance and noise in both): the pairing removes what the dances differ by on their own,
    so the margin is measured against its own spread rather than the rates' spread."""
    with_music, without = np.asarray(with_music, dtype=np.float64), np.asarray(without, dtype=np.float64)
    if with_music.shape != without.shape or with_music.ndim != 1 or len(with_music) < 2:
        raise ValueError(f"need two (N >= 2,) arrays of one shape, got {with_music.shape} and {without.shape}")
    difference = with_music - without
    return float(difference.mean()), float(difference.std(ddof=1) / np.sqrt(len(difference)))


def beat_align_score(
    motion_beats: np.ndarray,
    music_beats: np.ndarray,
    *,
    sigma: float = 3.0,
    over: Literal["music", "motion"] = "music",
) -> float:
    """Beat Align Score: the mean of exp(−d² / 2σ²), d the distance in frames from a beat to the nearest
    beat of the other kind; 0 when either list is empty.

    `over="music"` (the default) averages over music beats: Bailando's definition (Siyao et al. 2022,
    CVPR; the `BA` function of its code), which LODGE's evaluation code repeats; the paper follows LODGE
    on FineDance (its appendix B), so its BAS is this one. `over="motion"` averages over kinematic beats
    instead: the BeatAlign of AI Choreographer (Li et al. 2021, ICCV), which the paper cites beside
    LODGE. Both papers set σ = 3 frames, of 60 fps motion (AIST++; LODGE's code keeps σ² = 9 at 30 fps);
    σ is in frames of whatever rate the beats are given at.
    """
    if over not in ("music", "motion"):
        raise ValueError(f"over must be 'music' or 'motion', got {over!r}")
    motion_beats, music_beats = np.asarray(motion_beats), np.asarray(music_beats)
    if motion_beats.ndim != 1 or music_beats.ndim != 1:
        raise ValueError(f"beats must be 1-D frame indices, got {motion_beats.shape} and {music_beats.shape}")
    if len(motion_beats) == 0 or len(music_beats) == 0:
        return 0.0
    beats, others = (music_beats, motion_beats) if over == "music" else (motion_beats, music_beats)
    distance = np.abs(beats[:, None] - others[None, :]).min(axis=1)
    return float(np.mean(np.exp(-(distance**2) / (2 * sigma**2))))
