"""Retarget presets: the bone names and the root bone that engines and retargeters expect.

SMPL's 24 joints keep their hierarchy in every preset; a preset renames them after its target's own
skeleton and, for the engines, adds a root bone on the floor: the bone that Unreal's and Unity's root
motion and Mixamo-style retargeters read the ground-plane travel from. The root stands on the floor
exactly under the pelvis and carries its travel over the floor (no rotation: the heading stays on the
pelvis); the pelvis under it keeps only its height. With `in_place` the root stays where the motion
began, so the body moves on the spot. The rest pose is SMPL's T-pose on the body's own bone lengths.

Hand joints (SMPL 22, 23) map to the middle finger's first bone, the nearest named bone of each target.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from odoriko_core.skeleton import SMPL_JOINT_NAMES

__all__ = ["PRESETS", "SkeletonPreset", "preset", "root_tracks"]


@dataclass(frozen=True)
class SkeletonPreset:
    name: str
    bones: tuple[str, ...]
    """The name of each SMPL joint, in SMPL's joint order."""
    root: str | None
    """The floor root bone's name; None keeps SMPL's own tree, rooted at the pelvis."""

    def __post_init__(self) -> None:
        if len(self.bones) != len(SMPL_JOINT_NAMES) or len(set(self.bones)) != len(self.bones):
            raise ValueError(f"preset {self.name}: {len(SMPL_JOINT_NAMES)} distinct bone names needed")


_MIXAMO = (
    "Hips", "LeftUpLeg", "RightUpLeg", "Spine", "LeftLeg", "RightLeg", "Spine1", "LeftFoot", "RightFoot",
    "Spine2", "LeftToeBase", "RightToeBase", "Neck", "LeftShoulder", "RightShoulder", "Head", "LeftArm",
    "RightArm", "LeftForeArm", "RightForeArm", "LeftHand", "RightHand", "LeftHandMiddle1", "RightHandMiddle1",
)  # fmt: skip
_UE5 = (
    "pelvis", "thigh_l", "thigh_r", "spine_01", "calf_l", "calf_r", "spine_02", "foot_l", "foot_r", "spine_03",
    "ball_l", "ball_r", "neck_01", "clavicle_l", "clavicle_r", "head", "upperarm_l", "upperarm_r", "lowerarm_l",
    "lowerarm_r", "hand_l", "hand_r", "middle_01_l", "middle_01_r",
)  # fmt: skip
_UNITY = (
    "Hips", "LeftUpperLeg", "RightUpperLeg", "Spine", "LeftLowerLeg", "RightLowerLeg", "Chest", "LeftFoot",
    "RightFoot", "UpperChest", "LeftToes", "RightToes", "Neck", "LeftShoulder", "RightShoulder", "Head",
    "LeftUpperArm", "RightUpperArm", "LeftLowerArm", "RightLowerArm", "LeftHand", "RightHand",
    "LeftMiddleProximal", "RightMiddleProximal",
)  # fmt: skip

PRESETS = {
    "smpl": SkeletonPreset("smpl", SMPL_JOINT_NAMES, root=None),
    "mixamo": SkeletonPreset("mixamo", tuple(f"mixamorig:{bone}" for bone in _MIXAMO), root="mixamorig:Root"),
    "ue5": SkeletonPreset("ue5", _UE5, root="root"),
    "unity": SkeletonPreset("unity", _UNITY, root="Root"),
}
"""smpl: SMPL's joint names and tree. mixamo: Mixamo's `mixamorig:` names, which Mixamo-style retargeters
(Blender's Rokoko and Auto-Rig Pro, Unity and Unreal's Mixamo presets) map by name. ue5: the UE5 Manny /
Quinn skeleton's names under `root`. unity: Unity's Humanoid bone names, which its avatar mapping picks
up by name, under `Root`."""


def preset(name: str) -> SkeletonPreset:
    if name not in PRESETS:
        raise ValueError(f"unknown skeleton {name!r}: choose one of {', '.join(PRESETS)}")
    return PRESETS[name]


def root_tracks(pelvis: np.ndarray, *, in_place: bool) -> tuple[np.ndarray, np.ndarray]:
    """(floor, height), each (T, 3), of a pelvis track (T, 3) in the y-up export frame: the floor point
    under the pelvis (the first frame's, in place), where a root bone stands, and the pelvis's height
    above it; floor + height is the pelvis (in place: at the first frame's floor point)."""
    floor = pelvis * (1.0, 0.0, 1.0)
    if in_place:
        floor = np.broadcast_to(floor[:1], floor.shape)
    return floor, pelvis * (0.0, 1.0, 0.0)
