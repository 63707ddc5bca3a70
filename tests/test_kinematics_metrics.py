"""HEA, HSA, MCD and gait parameters on synthetic trajectories whose answers are known in closed form."""

from __future__ import annotations

import numpy as np
import pytest

from odoriko_core.motion.biomechanics import (
    gait_parameters,
    heading_frame,
    hip_ellipse_amplitude,
    hip_semi_major_axis,
    mean_joint_acceleration,
    mediolateral_com_displacement,
    treadmill_frame,
)

FPS = 20.0


def _body(frames: int, *, heading: float = 0.0) -> np.ndarray:
    """A stick body standing at the origin facing `heading` (0 = +y): hips 0.15 m apart."""
    joints = np.zeros((frames, 22, 3))
    joints[:, :, 2] = 1.0
    left = np.array([-np.cos(heading), -np.sin(heading), 0.0]) * 0.075  # left of a +y walker is −x
    joints[:, 1] += left
    joints[:, 2] -= left
    return joints


def _rotate(joints: np.ndarray, yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return joints @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]).T


def _with_hip_path(vertical: np.ndarray, forward: np.ndarray, lateral: np.ndarray | None = None) -> np.ndarray:
    joints = _body(len(vertical))
    offset = np.stack((np.zeros_like(vertical) if lateral is None else lateral, forward, vertical), axis=1)
    return joints + offset[:, None]


def test_mean_joint_acceleration_is_zero_at_constant_velocity_and_sees_a_blip() -> None:
    steady = _body(20) + np.arange(20)[:, None, None] * np.array([0.0, 0.05, 0.0])
    assert mean_joint_acceleration(steady) == pytest.approx(0.0, abs=1e-12)
    blip = steady.copy()
    blip[10, :, 2] += 0.01  # every joint 1 cm up on one frame: second differences 1, −2, 1 cm on 3 of 18
    assert mean_joint_acceleration(blip) == pytest.approx(0.04 / 18)


def test_heading_frame_turns_the_mean_facing_to_plus_y() -> None:
    joints = _body(10, heading=1.1)
    framed = heading_frame(joints)
    across = framed[:, 1] - framed[:, 2]
    assert np.allclose(across[:, 1], 0.0, atol=1e-12) and np.all(across[:, 0] < 0)


def test_hip_semi_major_axis_of_an_ellipse() -> None:
    t = np.arange(400) / 400 * 2 * np.pi * 4  # four whole periods
    a, b = 0.03, 0.01
    joints = _with_hip_path(a * np.cos(t), b * np.sin(t))
    # Over whole periods the covariance of (a cos, b sin) is diag(a², b²)/2.
    assert hip_semi_major_axis(joints) == pytest.approx(a / np.sqrt(2), rel=1e-2)


def test_hip_ellipse_amplitude_is_zero_for_a_circle_and_grows_with_eccentricity() -> None:
    t = np.arange(400) / 400 * 2 * np.pi * 4
    circle = _with_hip_path(0.02 * np.cos(t), 0.02 * np.sin(t))
    flat = _with_hip_path(0.03 * np.cos(t), 0.01 * np.sin(t))
    radius = np.hypot(0.03 * np.cos(t), 0.01 * np.sin(t))
    assert hip_ellipse_amplitude(circle) == pytest.approx(0.0, abs=1e-9)
    assert hip_ellipse_amplitude(flat) == pytest.approx(np.std(radius, ddof=1), rel=1e-9)


def test_mediolateral_displacement_removes_drift() -> None:
    t = np.arange(200) / FPS
    sway = 0.02 * np.sin(2 * np.pi * 1.0 * t)
    joints = _with_hip_path(np.zeros_like(t), np.zeros_like(t), lateral=sway + 0.3 * t)
    # A least-squares line takes a little of the sine with it, so the range is within 10 % of 2 × 2 cm.
    assert mediolateral_com_displacement(joints) == pytest.approx(0.04, rel=0.1)


def test_metrics_do_not_depend_on_the_walking_direction() -> None:
    t = np.arange(240) / FPS
    joints = _with_hip_path(
        0.02 * np.cos(4 * np.pi * t), 1.2 * t + 0.01 * np.sin(4 * np.pi * t), 0.02 * np.sin(2 * np.pi * t)
    )
    turned = _rotate(joints, 2.3) + np.array([3.0, -1.0, 0.0])
    for metric in (hip_ellipse_amplitude, hip_semi_major_axis, mediolateral_com_displacement):
        assert metric(treadmill_frame(turned)) == pytest.approx(metric(treadmill_frame(joints)), rel=1e-9)
    assert mediolateral_com_displacement(turned) == pytest.approx(mediolateral_com_displacement(joints), rel=1e-9)


def _bob(t: np.ndarray) -> np.ndarray:
    return 0.02 * np.cos(4 * np.pi * t)  # 2 Hz: the step frequency of a 120 steps/min walk


def test_treadmill_frame_removes_a_straight_progression() -> None:
    t = np.arange(240) / FPS
    walking = _with_hip_path(_bob(t), 1.2 * t)
    in_place = _with_hip_path(_bob(t), np.zeros_like(t))
    assert hip_semi_major_axis(walking) > 10 * hip_semi_major_axis(in_place)
    assert hip_semi_major_axis(treadmill_frame(walking)) == pytest.approx(
        hip_semi_major_axis(treadmill_frame(in_place)), rel=1e-9
    )
    # The smoother keeps next to nothing of a 2 Hz bob: it comes through all but 0.1 %.
    assert hip_semi_major_axis(treadmill_frame(walking)) == pytest.approx(hip_semi_major_axis(in_place), rel=5e-3)


def test_treadmill_frame_follows_a_curved_path() -> None:
    """A walker on a 3 m circle, facing along it, bobbing and swaying: the linear heading frame sees the
    curve (metres), the treadmill frame the same bob and sway as on a straight line."""
    t = np.arange(240) / FPS
    angle = 1.2 * t / 3.0
    curved = np.empty((len(t), 22, 3))
    for frame, (theta, time) in enumerate(zip(angle, t, strict=True)):
        body = _with_hip_path(_bob(time)[None], np.zeros(1), 0.02 * np.sin(2 * np.pi * time)[None])
        curved[frame] = _rotate(body, theta)[0] + np.array([3.0 * np.cos(theta), 3.0 * np.sin(theta), 0.0])
    straight = _with_hip_path(_bob(t), 1.2 * t, 0.02 * np.sin(2 * np.pi * t))
    for metric in (hip_ellipse_amplitude, hip_semi_major_axis, mediolateral_com_displacement):
        assert metric(treadmill_frame(curved)) == pytest.approx(metric(treadmill_frame(straight)), rel=0.03)
    assert hip_semi_major_axis(curved) > 0.5 and mediolateral_com_displacement(curved) > 0.5
    with pytest.raises(ValueError, match="sigma"):
        treadmill_frame(straight, sigma=0.0)


def test_gait_parameters_of_a_synthetic_stepper() -> None:
    """Feet alternately planted, each stride 1.4 m at 60 strides/min (120 steps/min), 1.4 m/s."""
    frames = 200
    t = np.arange(frames) / FPS
    joints = _body(frames)
    joints[:, 0, 1] = 1.4 * t
    for joint, side, lag in ((7, -0.05, 0.0), (8, 0.05, 0.5)):
        phase = t - lag
        cycle = np.floor(phase)
        within = phase - cycle
        swing = within > 0.6
        position = 1.4 * (cycle + 1.0 + np.where(swing, (within - 0.6) / 0.4, 0.0)) + 1.4 * lag - 0.7
        joints[:, joint] = np.stack(
            (np.full(frames, side), position, 0.08 + 0.1 * swing * np.sin(np.pi * (within - 0.6) / 0.4)), 1
        )
    result = gait_parameters(joints, fps=FPS)
    assert result.cadence == pytest.approx(120.0, rel=0.03)
    assert result.stride_length == pytest.approx(1.4, rel=0.03)
    assert result.speed == pytest.approx(1.4, rel=0.03)
    assert result.step_width == pytest.approx(0.1, rel=0.03)
