"""Joint tables shared by the body model, the motion representation, metrics and the keypoint encoders.

SMPL's 24-joint kinematic tree is the reference. HumanML3D (and the paper's 136-d representation) keeps
its first 22 joints, dropping the two hand joints. OpenPose-18 (the COCO-18 layout) is the 2D keypoint
format the estimation task reads.
"""

from __future__ import annotations

SMPL_JOINT_NAMES: tuple[str, ...] = (
    "pelvis",
    "left_hip",
    "right_hip",
    "spine1",
    "left_knee",
    "right_knee",
    "spine2",
    "left_ankle",
    "right_ankle",
    "spine3",
    "left_foot",
    "right_foot",
    "neck",
    "left_collar",
    "right_collar",
    "head",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hand",
    "right_hand",
)

SMPL_PARENTS: tuple[int, ...] = (-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21)

NUM_SMPL_JOINTS = 24

# Joints whose local rotations the representation stores: SMPL body joints 1..21 (root handled apart).
NUM_BODY_JOINTS = 21

LEFT_RIGHT_PAIRS: tuple[tuple[int, int], ...] = (
    (1, 2),
    (4, 5),
    (7, 8),
    (10, 11),
    (13, 14),
    (16, 17),
    (18, 19),
    (20, 21),
    (22, 23),
)

FOOT_JOINTS: tuple[int, ...] = (7, 8, 10, 11)  # ankles and toe bases: the contact points

OPENPOSE18_NAMES: tuple[str, ...] = (
    "nose",
    "neck",
    "right_shoulder",
    "right_elbow",
    "right_wrist",
    "left_shoulder",
    "left_elbow",
    "left_wrist",
    "right_hip",
    "right_knee",
    "right_ankle",
    "left_hip",
    "left_knee",
    "left_ankle",
    "right_eye",
    "left_eye",
    "right_ear",
    "left_ear",
)

NUM_OPENPOSE_JOINTS = 18
OPENPOSE18_LIMBS: tuple[tuple[int, int], ...] = (
    (1, 2), (2, 3), (3, 4), (1, 5), (5, 6), (6, 7), (1, 8), (8, 9), (9, 10), (1, 11), (11, 12), (12, 13),
    (1, 0), (0, 14), (14, 16), (0, 15), (15, 17),
)  # fmt: skip
"""The bones OpenPose draws between its 18 keypoints (parent, child)."""

# OpenPose-18 keypoints that correspond to an SMPL joint. SMPL's hip joints sit inside the pelvis, a few
# centimetres medial of where a 2D detector puts the hip; the map accepts that offset, as SMPLify does.
OPENPOSE18_FROM_SMPL_JOINT: dict[str, int] = {
    "neck": SMPL_JOINT_NAMES.index("neck"),
    "right_shoulder": SMPL_JOINT_NAMES.index("right_shoulder"),
    "right_elbow": SMPL_JOINT_NAMES.index("right_elbow"),
    "right_wrist": SMPL_JOINT_NAMES.index("right_wrist"),
    "left_shoulder": SMPL_JOINT_NAMES.index("left_shoulder"),
    "left_elbow": SMPL_JOINT_NAMES.index("left_elbow"),
    "left_wrist": SMPL_JOINT_NAMES.index("left_wrist"),
    "right_hip": SMPL_JOINT_NAMES.index("right_hip"),
    "right_knee": SMPL_JOINT_NAMES.index("right_knee"),
    "right_ankle": SMPL_JOINT_NAMES.index("right_ankle"),
    "left_hip": SMPL_JOINT_NAMES.index("left_hip"),
    "left_knee": SMPL_JOINT_NAMES.index("left_knee"),
    "left_ankle": SMPL_JOINT_NAMES.index("left_ankle"),
}

# The face points have no SMPL joint. They are read off head-surface landmark vertices that every body
# model file names (smplx's vertex_ids for real SMPL, the builder's landmarks for the bundled body).
OPENPOSE18_FROM_LANDMARK: dict[str, str] = {
    "nose": "nose",
    "right_eye": "reye",
    "left_eye": "leye",
    "right_ear": "rear",
    "left_ear": "lear",
}

assert set(OPENPOSE18_FROM_SMPL_JOINT) | set(OPENPOSE18_FROM_LANDMARK) == set(OPENPOSE18_NAMES)
assert len(SMPL_JOINT_NAMES) == len(SMPL_PARENTS) == NUM_SMPL_JOINTS
