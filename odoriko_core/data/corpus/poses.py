"""`Angles`: a clip's anatomical joint angles, addressed by name, and the body's standing pose.

Generators write degrees by joint and DOF name (`angles["left_knee", "flexion"] += …`); `rotations()`
turns them into SMPL local rotations through the conventions of `anatomy`.
"""

from __future__ import annotations

import numpy as np

from odoriko_core.data.corpus.anatomy import AXES, NUM_POSED_JOINTS, J, compose_pose
from odoriko_core.data.corpus.curves import keyframes
from odoriko_core.data.corpus.rules import BodyStyle

SIDES = ("left", "right")


class Angles:
    """(T, 22, 3) anatomical angles in degrees."""

    def __init__(self, values: np.ndarray) -> None:
        self.values = np.asarray(values, dtype=np.float64)

    @classmethod
    def repeat(cls, pose: np.ndarray, frames: int) -> Angles:
        return cls(np.repeat(np.asarray(pose, dtype=np.float64)[None], frames, axis=0))

    @property
    def frames(self) -> int:
        return int(self.values.shape[0])

    @staticmethod
    def _index(key: tuple[str, str]) -> tuple[int, int]:
        joint, dof = key
        index = J[joint]
        return index, AXES[index].dofs.index(dof)

    def __getitem__(self, key: tuple[str, str]) -> np.ndarray:
        joint, dof = self._index(key)
        return self.values[:, joint, dof]

    def __setitem__(self, key: tuple[str, str], value: np.ndarray | float) -> None:
        joint, dof = self._index(key)
        self.values[:, joint, dof] = value

    def rotations(self) -> np.ndarray:
        return compose_pose(np.radians(self.values))


def standing_pose(style: BodyStyle) -> np.ndarray:
    """(22, 3) degrees: relaxed upright stance, feet at the body's step width, arms clear of the torso."""
    a = style.anthropometry
    pose = Angles(np.zeros((1, NUM_POSED_JOINTS, 3)))
    stance = np.degrees(np.arcsin(np.clip((style.step_width - a.hip_width) / 2 / a.leg_length, -0.3, 0.3)))
    for side in SIDES:
        pose[f"{side}_hip", "abduction"] = stance
        pose[f"{side}_hip", "internal"] = -5.0  # feet turned slightly out
        pose[f"{side}_hip", "flexion"] = 2.0
        pose[f"{side}_knee", "flexion"] = 3.0
        pose[f"{side}_shoulder", "abduction"] = style.arm_clearance_deg
        pose[f"{side}_shoulder", "flexion"] = 2.0
        pose[f"{side}_elbow", "flexion"] = 12.0
        pose[f"{side}_wrist", "flexion"] = 5.0
    return pose.values[0]


def add_keyed(angles: Angles, t: np.ndarray, keys: dict[tuple[str, str], list[tuple[float, float]]]) -> None:
    """Add ease-in-out keyframed deltas (degrees at seconds) to named DOFs; "spine" spreads over three joints."""
    for (joint, dof), track in keys.items():
        curve = keyframes(t, track)
        if joint == "spine":
            for name in ("spine1", "spine2", "spine3"):
                angles[name, dof] = angles[name, dof] + curve / 3.0
        else:
            angles[joint, dof] = angles[joint, dof] + curve


def leg_from_world(angles: Angles, side: str, *, thigh: np.ndarray, shank_lean: np.ndarray) -> None:
    """Set hip and knee flexion from world leg angles: `thigh` forward of vertical, `shank_lean` the shank's
    forward lean (the knee ahead of the ankle), both in degrees, given the pelvis tilt already set."""
    tilt = angles["pelvis", "anterior_tilt"]
    angles[f"{side}_hip", "flexion"] = thigh + tilt
    angles[f"{side}_knee", "flexion"] = thigh + shank_lean
