"""The designed skeleton: the 24 joints from a gender's dimensions and the controls."""

from __future__ import annotations

import numpy as np

from odoriko_core.body.build.constants import NUM_JOINTS
from odoriko_core.body.build.dims import Controls, Dims


def design_joints(dims: Dims, ctl: Controls) -> np.ndarray:
    """The 24 SMPL joints (T-pose, y up, facing +z, left = +x) for dimensions and controls."""
    j = np.zeros((NUM_JOINTS, 3))
    girth = ctl.girth - 1.0
    # Heavier legs spread a little so the inner thighs keep their gap, and a heavier chest pushes the
    # arms out; wider hips move the hip joints a little.
    shoulder_x = dims.shoulder_half + ctl.shoulders + 0.6 * girth * dims.torso_a[6]
    hip_x = dims.hip_half + 0.25 * ctl.hips + 0.35 * girth * dims.thigh_r[0]
    knee_x = dims.knee_half + 0.15 * ctl.hips + 0.9 * girth * dims.thigh_r[1]
    ankle_x = dims.ankle_half + 0.1 * ctl.hips + 0.9 * girth * dims.calf_r[0]
    pelvis = np.array([0.0, dims.pelvis_y, 0.0])
    j[0] = pelvis
    spine = [length * ctl.torso for length in dims.spine]
    j[3] = pelvis + (0.0, spine[0], -0.015)
    j[6] = j[3] + (0.0, spine[1], 0.005)
    j[9] = j[6] + (0.0, spine[2], 0.005)
    j[12] = j[9] + (0.0, spine[3], -0.015)
    j[15] = j[12] + (0.0, dims.neck_length, 0.035)
    for side, (hip, knee, ankle, foot, collar, shoulder, elbow, wrist, hand) in (
        (1.0, (1, 4, 7, 10, 13, 16, 18, 20, 22)),
        (-1.0, (2, 5, 8, 11, 14, 17, 19, 21, 23)),
    ):
        j[hip] = pelvis + (side * hip_x, -dims.hip_drop, 0.0)
        j[knee] = (side * knee_x, j[hip, 1] - dims.thigh * ctl.legs, 0.010)
        j[ankle] = (side * ankle_x, j[knee, 1] - dims.shin * ctl.legs, -0.020)
        sole = j[ankle, 1] - dims.ankle_height
        j[foot] = (side * (ankle_x + 0.012), sole + 0.026, -0.020 + dims.foot_forward)
        j[collar] = (side * (dims.collar_half + 0.4 * ctl.shoulders), j[12, 1] - dims.collar_drop, -0.010)
        j[shoulder] = (side * shoulder_x, j[12, 1] - dims.shoulder_drop, -0.020)
        j[elbow] = j[shoulder] + (side * dims.upper_arm * ctl.arms, -0.006, -0.012)
        j[wrist] = j[elbow] + (side * dims.forearm * ctl.arms, 0.004, 0.0)
        j[hand] = j[wrist] + (side * dims.palm, -0.004, 0.0)
    return scale_about(j, pelvis, ctl.size)


def scale_about(points: np.ndarray, centre: np.ndarray, factor: float) -> np.ndarray:
    """Uniform scaling about a point; the size control applies it to every position and radius."""
    return centre + factor * (np.asarray(points, dtype=np.float64) - centre)


def sole_height(dims: Dims, ctl: Controls, joints: np.ndarray) -> float:
    """y of the flat foot sole: the ankle height below the ankle joint."""
    return float(joints[7, 1] - dims.ankle_height * ctl.size)
