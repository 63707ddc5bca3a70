"""Analytic two-bone IK for legs and arms, for closed-chain poses angle curves cannot keep consistent
(both feet planted in a lunge or a sway, hands meeting in a clap).

The middle joint is a hinge in SMPL's rest frame (knee: +x, left elbow: −y, right elbow: +y). The hinge
angle comes from the law of cosines on the real, slightly non-collinear rest bones; the upper bone is
then turned so the chain reaches the target with the middle joint towards a pole direction.
"""

from __future__ import annotations

import numpy as np

from odoriko_core.data.corpus.anatomy import J
from odoriko_core.data.corpus.rig import Rig

LIMBS = {
    ("left", "leg"): (J["left_hip"], J["left_knee"], J["left_ankle"], np.array([1.0, 0.0, 0.0])),
    ("right", "leg"): (J["right_hip"], J["right_knee"], J["right_ankle"], np.array([1.0, 0.0, 0.0])),
    ("left", "arm"): (J["left_shoulder"], J["left_elbow"], J["left_wrist"], np.array([0.0, -1.0, 0.0])),
    ("right", "arm"): (J["right_shoulder"], J["right_elbow"], J["right_wrist"], np.array([0.0, 1.0, 0.0])),
}


def _axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(T,) angles about one unit axis → (T, 3, 3), by Rodrigues."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    sin, cos = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + sin * k + (1.0 - cos) * (k @ k)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def _hinge_angle(upper: np.ndarray, lower: np.ndarray, hinge: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """θ ≥ 0 with |upper + R_hinge(θ)·lower| = reach, clamped to what the limb can span."""
    along = (upper @ hinge) * (lower @ hinge)
    b = upper @ lower - along
    e = upper @ np.cross(hinge, lower)
    c = (reach**2 - upper @ upper - lower @ lower) / 2.0 - along
    amplitude = np.hypot(b, e)
    phase = np.arctan2(e, b)
    return phase + np.arccos(np.clip(c / amplitude, -1.0, 1.0))


def solve_limb(
    rig: Rig, local: np.ndarray, pelvis: np.ndarray, *, side: str, limb: str, target: np.ndarray, pole: np.ndarray
) -> np.ndarray:
    """Return `local` with the limb's upper and middle joints set so its end joint reaches `target`.

    `local` (T, 22, 3, 3) has the world root orientation at joint 0; `pelvis`, `target` and `pole` are
    (T, 3) in the same world frame.
    """
    upper_joint, middle_joint, end_joint, hinge = LIMBS[(side, limb)]
    upper_rest = rig.offsets[middle_joint]
    lower_rest = rig.offsets[end_joint]
    pose = rig.forward(local, pelvis)
    root = pose.positions[:, upper_joint]
    parent = pose.rotations[:, rig.parents[upper_joint]]
    reach_vector = target - root
    reach = np.linalg.norm(reach_vector, axis=-1)
    theta = np.clip(_hinge_angle(upper_rest, lower_rest, hinge, reach), 0.0, np.radians(150.0))
    bend = _axis_angle(hinge, theta)
    chain = upper_rest + np.einsum("tij,j->ti", bend, lower_rest)
    rest_a = _unit(chain)
    rest_b = _unit(hinge - np.sum(hinge * rest_a, axis=-1, keepdims=True) * rest_a)
    world_a = _unit(reach_vector)
    world_b = _unit(np.cross(pole, world_a))
    rest_frame = np.stack((rest_a, rest_b, np.cross(rest_a, rest_b)), axis=-1)
    world_frame = np.stack((world_a, world_b, np.cross(world_a, world_b)), axis=-1)
    upper_world = world_frame @ np.swapaxes(rest_frame, -1, -2)
    local = local.copy()
    local[:, upper_joint] = np.einsum("tji,tjk->tik", parent, upper_world)
    local[:, middle_joint] = bend
    return local
