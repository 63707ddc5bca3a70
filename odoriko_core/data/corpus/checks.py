"""Physical sanity measures of generated clips: foot skating, floor penetration, joint limits, leg clearance.

Foot skating uses the usual joint heuristic: a foot joint (ankle or toe base) is in contact while it is
within 5 cm of its planted height (the 5th percentile of its height over the clip) and moves slower
than 5 cm/frame (1 m/s — a swinging foot moves 2–5 m/s). Skating is its horizontal speed in those
frames; the skating ratio is the share of contact frames above 2.5 cm/frame (the foot-skating-ratio
threshold of GMD and later text-to-motion work).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from odoriko_core.data.corpus.anatomy import (
    AXES,
    LIMIT_GROUP,
    LIMITS_DEG,
    J,
    axis_rotation,
    decompose,
    decompose_shoulder,
)
from odoriko_core.data.corpus.blend import yaw_of
from odoriko_core.data.corpus.rig import REST_TO_WORLD
from odoriko_core.skeleton import SMPL_JOINT_NAMES

FOOT_JOINTS = (J["left_ankle"], J["right_ankle"], J["left_foot"], J["right_foot"])
CONTACT_HEIGHT = 0.05  # m above the planted height
CONTACT_SPEED = 0.05  # m/frame
SKATE_THRESHOLD = 0.025  # m/frame


@dataclass(frozen=True)
class Skating:
    mean: float  # m/frame over contact frames
    p95: float
    ratio: float  # share of contact frames above SKATE_THRESHOLD
    frames: int  # contact frames measured


def foot_skating(joints: np.ndarray) -> Skating:
    speeds = []
    for joint in FOOT_JOINTS:
        z = joints[:, joint, 2]
        low = z < np.percentile(z, 5) + CONTACT_HEIGHT
        step = np.diff(joints[:, joint], axis=0)
        horizontal = np.linalg.norm(step[:, :2], axis=1)
        contact = low[1:] & low[:-1] & (np.linalg.norm(step, axis=1) < CONTACT_SPEED)
        speeds.append(horizontal[contact])
    speed = np.concatenate(speeds)
    if speed.size == 0:
        return Skating(mean=0.0, p95=0.0, ratio=0.0, frames=0)
    return Skating(
        mean=float(speed.mean()),
        p95=float(np.percentile(speed, 95)),
        ratio=float(np.mean(speed > SKATE_THRESHOLD)),
        frames=int(speed.size),
    )


def joint_angles_deg(global_orient: np.ndarray, body_pose: np.ndarray) -> np.ndarray:
    """(T, 22, 3) anatomical angles of a clip; the pelvis is measured in its own heading frame."""
    frames = len(global_orient)
    root = Rotation.from_rotvec(global_orient).as_matrix()
    pelvis = REST_TO_WORLD.T @ axis_rotation("z", -yaw_of(root)) @ root
    local = Rotation.from_rotvec(body_pose.reshape(-1, 3)).as_matrix().reshape(frames, -1, 3, 3)
    matrices = np.concatenate((pelvis[:, None], local), axis=1)
    shoulders = (J["left_shoulder"], J["right_shoulder"])
    angles = [
        decompose_shoulder(j, matrices[:, j]) if j in shoulders else decompose(j, matrices[:, j]) for j in range(22)
    ]
    return np.degrees(np.stack(angles, axis=1))


def limit_violations(global_orient: np.ndarray, body_pose: np.ndarray, *, tolerance: float = 1.0) -> list[str]:
    """Every (joint, DOF) that leaves its range in LIMITS_DEG by more than `tolerance` degrees."""
    angles = joint_angles_deg(global_orient, body_pose)
    problems = []
    for joint in range(22):
        limits = LIMITS_DEG[LIMIT_GROUP[joint]]
        for dof, (low, high) in enumerate(limits):
            values = angles[:, joint, dof]
            worst = values.min() if values.min() < low - tolerance else values.max()
            if worst < low - tolerance or worst > high + tolerance:
                name = AXES[joint].dofs[dof]
                problems.append(f"{name} of {SMPL_JOINT_NAMES[joint]}: {worst:.1f}° outside [{low}, {high}]")
    return problems


def leg_clearance(joints: np.ndarray) -> float:
    """Smallest distance between the left and right knees or ankles (metres)."""
    pairs = ((J["left_knee"], J["right_knee"]), (J["left_ankle"], J["right_ankle"]))
    return float(min(np.linalg.norm(joints[:, a] - joints[:, b], axis=1).min() for a, b in pairs))
