"""Anatomical joint angles ↔ SMPL local rotations, and the corpus's joint-limit table.

SMPL's local rotations act in its rest frame (y up, body facing +z, left = +x). Generators think in
anatomical angles instead (hip flexion, knee flexion, shoulder abduction …), so each joint names its
three degrees of freedom and how they map onto rest-frame axes:

    R_local = R_a(s_a·q_a) · R_b(s_b·q_b) · R_c(s_c·q_c) · R_neutral

with the axis order `abc`, per-side signs s, and a neutral rotation (arms hang down at zero; the SMPL
rest pose is a T-pose). Positive flexion always moves a limb forward (knees and elbows: the distal
segment folds the natural way), positive abduction away from the midline, positive rotation of the
spine turns the chest to the left.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from odoriko_core.skeleton import SMPL_JOINT_NAMES

J = {name: index for index, name in enumerate(SMPL_JOINT_NAMES)}
NUM_POSED_JOINTS = 22  # pelvis + the 21 body joints; SMPL's hand joints stay at rest


@dataclass(frozen=True)
class JointAxes:
    order: str  # rest-frame axes, outermost first
    signs: tuple[float, float, float]
    dofs: tuple[str, str, str]
    neutral_z_deg: float = 0.0  # applied first: the arm-down neutral of the shoulders


def _sided(left: JointAxes, mirror: tuple[float, float, float]) -> tuple[JointAxes, JointAxes]:
    right_signs = tuple(s * m for s, m in zip(left.signs, mirror, strict=True))
    right = JointAxes(left.order, right_signs, left.dofs, -left.neutral_z_deg)  # type: ignore[arg-type]
    return left, right


_SPINE = JointAxes("xzy", (1.0, -1.0, 1.0), ("flexion", "bend_left", "rotate_left"))
# Mirroring across the sagittal plane (x → −x) flips rotations about y and z, keeps those about x.
_MIRROR = {"x": 1.0, "y": -1.0, "z": -1.0}


def _mirror(order: str) -> tuple[float, float, float]:
    return tuple(_MIRROR[axis] for axis in order)  # type: ignore[return-value]


_HIP = _sided(JointAxes("xzy", (-1.0, 1.0, -1.0), ("flexion", "abduction", "internal")), _mirror("xzy"))
_KNEE = _sided(JointAxes("xzy", (1.0, 1.0, -1.0), ("flexion", "varus", "internal")), _mirror("xzy"))
_ANKLE = _sided(JointAxes("xzy", (-1.0, -1.0, -1.0), ("dorsiflexion", "inversion", "toe_in")), _mirror("xzy"))
_TOE = _sided(JointAxes("xzy", (-1.0, 1.0, 1.0), ("extension", "unused_z", "unused_y")), _mirror("xzy"))
_COLLAR = _sided(JointAxes("zyx", (1.0, -1.0, 1.0), ("elevation", "protraction", "twist")), _mirror("zyx"))
_SHOULDER = _sided(JointAxes("xzy", (-1.0, 1.0, -1.0), ("flexion", "abduction", "internal"), -90.0), _mirror("xzy"))
_ELBOW = _sided(JointAxes("yxz", (-1.0, 1.0, 1.0), ("flexion", "unused_x", "unused_z")), _mirror("yxz"))
_WRIST = _sided(JointAxes("zyx", (-1.0, -1.0, 1.0), ("flexion", "deviation", "twist")), _mirror("zyx"))

AXES: dict[int, JointAxes] = {
    J["pelvis"]: JointAxes("yzx", (1.0, -1.0, 1.0), ("rotate_left", "bend_left", "anterior_tilt")),
    J["left_hip"]: _HIP[0],
    J["right_hip"]: _HIP[1],
    J["spine1"]: _SPINE,
    J["left_knee"]: _KNEE[0],
    J["right_knee"]: _KNEE[1],
    J["spine2"]: _SPINE,
    J["left_ankle"]: _ANKLE[0],
    J["right_ankle"]: _ANKLE[1],
    J["spine3"]: _SPINE,
    J["left_foot"]: _TOE[0],
    J["right_foot"]: _TOE[1],
    J["neck"]: _SPINE,
    J["left_collar"]: _COLLAR[0],
    J["right_collar"]: _COLLAR[1],
    J["head"]: _SPINE,
    J["left_shoulder"]: _SHOULDER[0],
    J["right_shoulder"]: _SHOULDER[1],
    J["left_elbow"]: _ELBOW[0],
    J["right_elbow"]: _ELBOW[1],
    J["left_wrist"]: _WRIST[0],
    J["right_wrist"]: _WRIST[1],
}

# Degrees, per DOF in the order of AXES[j].dofs: the range the corpus may use. Chosen inside healthy
# active ranges of motion (AAOS norms, Soucie et al. 2011), so a generator that leaves them is a bug.
# Shoulders read through `decompose_shoulder`, which resolves the Euler ambiguity past 90° abduction.
LIMITS_DEG: dict[str, tuple[tuple[float, float], tuple[float, float], tuple[float, float]]] = {
    "pelvis": ((-45.0, 45.0), (-20.0, 20.0), (-30.0, 70.0)),
    "hip": ((-35.0, 125.0), (-30.0, 50.0), (-40.0, 45.0)),
    "knee": ((0.0, 150.0), (-5.0, 5.0), (-10.0, 10.0)),
    "ankle": ((-50.0, 40.0), (-30.0, 30.0), (-35.0, 35.0)),
    "toe": ((-30.0, 60.0), (-5.0, 5.0), (-5.0, 5.0)),
    "spine": ((-25.0, 45.0), (-25.0, 25.0), (-30.0, 30.0)),
    "neck": ((-45.0, 50.0), (-35.0, 35.0), (-50.0, 50.0)),
    "collar": ((-15.0, 40.0), (-25.0, 30.0), (-20.0, 20.0)),
    "shoulder": ((-60.0, 180.0), (-40.0, 180.0), (-95.0, 95.0)),
    "elbow": ((0.0, 150.0), (-5.0, 5.0), (-5.0, 5.0)),
    "wrist": ((-70.0, 70.0), (-30.0, 30.0), (-80.0, 80.0)),
}

LIMIT_GROUP: dict[int, str] = {
    J["pelvis"]: "pelvis",
    J["left_hip"]: "hip",
    J["right_hip"]: "hip",
    J["spine1"]: "spine",
    J["spine2"]: "spine",
    J["spine3"]: "spine",
    J["left_knee"]: "knee",
    J["right_knee"]: "knee",
    J["left_ankle"]: "ankle",
    J["right_ankle"]: "ankle",
    J["left_foot"]: "toe",
    J["right_foot"]: "toe",
    J["neck"]: "neck",
    J["head"]: "neck",
    J["left_collar"]: "collar",
    J["right_collar"]: "collar",
    J["left_shoulder"]: "shoulder",
    J["right_shoulder"]: "shoulder",
    J["left_elbow"]: "elbow",
    J["right_elbow"]: "elbow",
    J["left_wrist"]: "wrist",
    J["right_wrist"]: "wrist",
}


def axis_rotation(axis: str, angle: np.ndarray) -> np.ndarray:
    """(...,) radians → (..., 3, 3) rotations about a coordinate axis ("x", "y" or "z")."""
    angle = np.asarray(angle, dtype=np.float64)
    cos, sin = np.cos(angle), np.sin(angle)
    zero, one = np.zeros_like(angle), np.ones_like(angle)
    rows = {
        "x": (one, zero, zero, zero, cos, -sin, zero, sin, cos),
        "y": (cos, zero, sin, zero, one, zero, -sin, zero, cos),
        "z": (cos, -sin, zero, sin, cos, zero, zero, zero, one),
    }[axis]
    return np.stack(rows, axis=-1).reshape(*angle.shape, 3, 3)


def compose(joint: int, angles: np.ndarray) -> np.ndarray:
    """(T, 3) anatomical angles in radians → (T, 3, 3) SMPL local rotations."""
    axes = AXES[joint]
    angles = np.asarray(angles, dtype=np.float64)
    result = axis_rotation("z", np.full(angles.shape[:-1], np.radians(axes.neutral_z_deg)))
    for k in reversed(range(3)):
        result = axis_rotation(axes.order[k], axes.signs[k] * angles[..., k]) @ result
    return result


def decompose(joint: int, rotations: np.ndarray) -> np.ndarray:
    """(T, 3, 3) SMPL local rotations → (T, 3) anatomical angles in radians (inverse of `compose`)."""
    axes = AXES[joint]
    neutral = axis_rotation("z", np.radians(axes.neutral_z_deg))
    euler = Rotation.from_matrix(np.asarray(rotations) @ neutral.T).as_euler(axes.order.upper())
    return euler * np.asarray(axes.signs)


def compose_pose(angles: np.ndarray) -> np.ndarray:
    """(T, 22, 3) anatomical angles (radians) → (T, 22, 3, 3) local rotations (joint 0: pelvis)."""
    return np.stack([compose(joint, angles[:, joint]) for joint in range(NUM_POSED_JOINTS)], axis=1)


def decompose_shoulder(joint: int, rotations: np.ndarray) -> np.ndarray:
    """`decompose` for a shoulder, resolving the Euler ambiguity of an arm raised past 90° abduction.

    There the standard solution reads (flexion ± 180°, 180° − abduction, twist ± 180°); both triples are
    the same rotation, and when the standard one has both flexion and twist past 90° the other is the
    anatomical reading.
    """
    principal = decompose(joint, rotations)
    signs = np.asarray(AXES[joint].signs)
    raw = principal * signs
    alternative = np.stack((raw[:, 0] + np.pi, np.pi - raw[:, 1], raw[:, 2] + np.pi), axis=1)
    alternative = (np.mod(alternative + np.pi, 2 * np.pi) - np.pi) * signs
    flipped = (np.abs(principal[:, 0]) > np.pi / 2) & (np.abs(principal[:, 2]) > np.pi / 2)
    return np.where(flipped[:, None], alternative, principal)
