"""HumanML3D's 263-d motion vectors (Guo et al. 2022), computed from 22 world joints.

Guo et al.'s released text–motion evaluator reads motion only in this form, so generated clips must be
turned into it the way HumanML3D turned AMASS into `new_joint_vecs/`: the joints are swapped from z-up
into HumanML3D's y-up frame (their `trans_matrix`, which also mirrors handedness), retargeted onto one
reference skeleton (theirs is `new_joints/000021.npy`'s first frame) by inverse then forward kinematics,
dropped onto the floor, centred and turned to face +z on the first frame. Per frame t < T-1:

    [ root yaw velocity (1) | root xz velocity in the heading frame (2) | root height (1)
    | joints 1..21 relative to the root in the heading frame (63) | joints 1..21 as continuous 6-D (126)
    | every joint's velocity in the heading frame (66) | foot contacts, left then right (4) ]

Their code is followed where it is odd, because the released evaluator was trained on its output: the
inverse kinematics names the hips in the opposite order to the rest of the pipeline (so the hips' term
partly cancels the shoulders' in the facing direction), its first frame's root rotation is the identity,
and the root rotation enters the 263 numbers as arcsin of a quaternion component (a half angle).
`recover_from_ric` is their inverse for the root and the relative joints, the check that a vector
reads back as the motion it came from.
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.ndimage import gaussian_filter1d

from odoriko_core.rotations import (
    matrix_to_rot6d,
    quaternion_apply,
    quaternion_between,
    quaternion_conjugate,
    quaternion_multiply,
    quaternion_to_matrix,
)

__all__ = [
    "HUMANML3D_VECTOR_DIM",
    "canonical_joints",
    "humanml3d_vectors",
    "recover_from_ric",
    "skeleton_offsets",
]

NUM_JOINTS = 22
HUMANML3D_VECTOR_DIM = 4 + (NUM_JOINTS - 1) * 9 + NUM_JOINTS * 3 + 4

# HumanML3D's unit bone directions (paramUtil.t2m_raw_offsets) and its five chains.
RAW_OFFSETS = np.array(
    [
        [0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, -1, 0], [0, 1, 0], [0, -1, 0],
        [0, -1, 0], [0, 1, 0], [0, 0, 1], [0, 0, 1], [0, 1, 0], [1, 0, 0], [-1, 0, 0], [0, 0, 1],
        [0, -1, 0], [0, -1, 0], [0, -1, 0], [0, -1, 0], [0, -1, 0], [0, -1, 0],
    ],
    dtype=np.float64,
)  # fmt: skip
KINEMATIC_CHAINS = ((0, 2, 5, 8, 11), (0, 1, 4, 7, 10), (0, 3, 6, 9, 12, 15), (9, 14, 17, 19, 21), (9, 13, 16, 18, 20))
PARENTS = [-1] + [0] * (NUM_JOINTS - 1)
for _chain in KINEMATIC_CHAINS:
    for _parent, _child in zip(_chain[:-1], _chain[1:], strict=True):
        PARENTS[_child] = _parent

RIGHT_HIP, LEFT_HIP, RIGHT_SHOULDER, LEFT_SHOULDER = 2, 1, 17, 16
LEFT_FOOT, RIGHT_FOOT = (7, 10), (8, 11)
LOWER_LEG = (5, 8)
FOOT_CONTACT_THRESHOLD = 0.002  # squared metres per frame, theirs
FORWARD_SMOOTHING_SIGMA = 20.0  # frames, theirs
# z-up (AMASS, this project) to HumanML3D's y-up, applied as joints @ Z_UP_TO_HUMANML3D.
Z_UP_TO_HUMANML3D = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])

_UP = torch.tensor([0.0, 1.0, 0.0], dtype=torch.float64)
_FORWARD = torch.tensor([0.0, 0.0, 1.0], dtype=torch.float64)


def skeleton_offsets(joints: np.ndarray) -> np.ndarray:
    """(22, 3) bone offsets of one frame of y-up joints: the unit directions scaled to its bone lengths."""
    joints = np.asarray(joints, dtype=np.float64)
    lengths = np.linalg.norm(joints[1:] - joints[PARENTS[1:]], axis=-1)
    return np.concatenate([RAW_OFFSETS[:1], RAW_OFFSETS[1:] * lengths[:, None]])


def _facing(joints: torch.Tensor, hips: tuple[int, int]) -> torch.Tensor:
    """(T, 3) unit forward directions from the hip and shoulder lines, as their code builds them."""
    first_hip, second_hip = hips
    across = (joints[:, first_hip] - joints[:, second_hip]) + (joints[:, RIGHT_SHOULDER] - joints[:, LEFT_SHOULDER])
    across = across / across.norm(dim=-1, keepdim=True)
    forward = torch.linalg.cross(_UP.expand_as(across), across, dim=-1)
    return forward / forward.norm(dim=-1, keepdim=True)


def _inverse_kinematics(joints: torch.Tensor, *, smooth_forward: bool) -> torch.Tensor:
    """(T, 22, 4) local rotations taking the unit offsets onto the bones, root from the facing direction."""
    forward = _facing(joints, (LEFT_HIP, RIGHT_HIP))  # their Skeleton.inverse_kinematics_np's hip order
    if smooth_forward:
        forward = torch.from_numpy(gaussian_filter1d(forward.numpy(), FORWARD_SMOOTHING_SIGMA, axis=0, mode="nearest"))
        forward = forward / forward.norm(dim=-1, keepdim=True)
    root = quaternion_between(forward, _FORWARD.expand_as(forward)).clone()
    root[0] = torch.tensor([1.0, 0.0, 0.0, 0.0], dtype=torch.float64)
    local = torch.zeros(*joints.shape[:2], 4, dtype=torch.float64)
    local[:, 0] = root
    raw = torch.from_numpy(RAW_OFFSETS)
    for chain in KINEMATIC_CHAINS:
        accumulated = root
        for parent, child in zip(chain[:-1], chain[1:], strict=True):
            bone = joints[:, child] - joints[:, parent]
            bone = bone / bone.norm(dim=-1, keepdim=True)
            turn = quaternion_between(raw[child].expand_as(bone), bone)
            local[:, child] = quaternion_multiply(quaternion_conjugate(accumulated), turn)
            accumulated = quaternion_multiply(accumulated, local[:, child])
    return local


def _forward_kinematics(local: torch.Tensor, root_positions: torch.Tensor, offsets: np.ndarray) -> torch.Tensor:
    joints = torch.zeros(*local.shape[:2], 3, dtype=torch.float64)
    joints[:, 0] = root_positions
    offsets_t = torch.from_numpy(offsets).expand(local.shape[0], -1, -1)
    for chain in KINEMATIC_CHAINS:
        accumulated = local[:, 0]
        for parent, child in zip(chain[:-1], chain[1:], strict=True):
            accumulated = quaternion_multiply(accumulated, local[:, child])
            joints[:, child] = quaternion_apply(accumulated, offsets_t[:, child]) + joints[:, parent]
    return joints


def _check_joints(joints: np.ndarray) -> np.ndarray:
    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 3 or joints.shape[1:] != (NUM_JOINTS, 3) or len(joints) < 2:
        raise ValueError(f"joints must be (T >= 2, {NUM_JOINTS}, 3), got {joints.shape}")
    if not np.isfinite(joints).all():
        raise ValueError("joints must be finite")
    return joints


def canonical_joints(joints_z_up: np.ndarray, target_offsets: np.ndarray) -> np.ndarray:
    """(T, 22, 3) y-up joints as HumanML3D stores them (`new_joints/`): on the reference skeleton, on the
    floor, the first frame's root over the origin and facing +z."""
    joints = _check_joints(joints_z_up) @ Z_UP_TO_HUMANML3D
    target_offsets = np.asarray(target_offsets, dtype=np.float64)
    if target_offsets.shape != (NUM_JOINTS, 3):
        raise ValueError(f"target_offsets must be ({NUM_JOINTS}, 3), got {target_offsets.shape}")
    source_offsets = skeleton_offsets(joints[0])
    leg = list(LOWER_LEG)
    scale = np.abs(target_offsets[leg]).max(axis=1).sum() / np.abs(source_offsets[leg]).max(axis=1).sum()
    positions = torch.from_numpy(joints)
    local = _inverse_kinematics(positions, smooth_forward=False)
    positions = _forward_kinematics(local, positions[:, 0] * scale, target_offsets)
    positions[..., 1] -= positions[..., 1].min()
    positions = positions - positions[0, 0] * torch.tensor([1.0, 0.0, 1.0], dtype=torch.float64)
    facing = _facing(positions[:1], (RIGHT_HIP, LEFT_HIP))  # process_file's hip order
    turn = quaternion_between(facing, _FORWARD[None])
    return quaternion_apply(turn.expand(*positions.shape[:2], 4), positions).numpy()


def humanml3d_vectors(
    joints_z_up: np.ndarray, target_offsets: np.ndarray, *, feet_threshold: float = FOOT_CONTACT_THRESHOLD
) -> np.ndarray:
    """(T-1, 263) float32 HumanML3D vectors of (T, 22, 3) z-up world joints, in metres at 20 fps."""
    positions = torch.from_numpy(canonical_joints(joints_z_up, target_offsets))
    frames = positions.shape[0]
    steps = positions[1:] - positions[:-1]
    contacts = [
        ((steps[:, list(foot)] ** 2).sum(-1) < feet_threshold).to(torch.float64) for foot in (LEFT_FOOT, RIGHT_FOOT)
    ]
    local = _inverse_kinematics(positions, smooth_forward=True)
    root_rotation = local[:, 0]
    matrices = quaternion_to_matrix(local)
    continuous_6d = matrix_to_rot6d(matrices.transpose(-1, -2))  # their cont6d: the first two *columns*
    root_velocity = quaternion_apply(root_rotation[1:], positions[1:, 0] - positions[:-1, 0])
    yaw_step = quaternion_multiply(root_rotation[1:], quaternion_conjugate(root_rotation[:-1]))
    relative = positions.clone()
    relative[..., [0, 2]] -= positions[:, :1, [0, 2]]
    relative = quaternion_apply(root_rotation[:, None].expand(-1, NUM_JOINTS, -1), relative)
    joint_velocity = quaternion_apply(root_rotation[:-1, None].expand(-1, NUM_JOINTS, -1), steps)
    vectors = torch.cat(
        [
            torch.arcsin(yaw_step[:, 2:3]),
            root_velocity[:, [0, 2]],
            relative[:-1, 0, 1:2],
            relative[:-1, 1:].reshape(frames - 1, -1),
            continuous_6d[:-1, 1:].reshape(frames - 1, -1),
            joint_velocity.reshape(frames - 1, -1),
            *contacts,
        ],
        dim=-1,
    )
    return vectors.to(torch.float32).numpy()


def recover_from_ric(vectors: np.ndarray) -> np.ndarray:
    """(T, 22, 3) y-up joints from (T, 263) vectors' root and relative-joint channels (their inverse)."""
    data = torch.as_tensor(np.asarray(vectors), dtype=torch.float64)
    if data.ndim != 2 or data.shape[1] != HUMANML3D_VECTOR_DIM:
        raise ValueError(f"vectors must be (T, {HUMANML3D_VECTOR_DIM}), got {tuple(data.shape)}")
    angle = torch.zeros(len(data), dtype=torch.float64)
    angle[1:] = data[:-1, 0]
    angle = torch.cumsum(angle, dim=0)
    rotation = torch.zeros(len(data), 4, dtype=torch.float64)
    rotation[:, 0], rotation[:, 2] = torch.cos(angle), torch.sin(angle)
    root = torch.zeros(len(data), 3, dtype=torch.float64)
    root[1:, [0, 2]] = data[:-1, 1:3]
    root = torch.cumsum(quaternion_apply(quaternion_conjugate(rotation), root), dim=0)
    root[:, 1] = data[:, 3]
    joints = data[:, 4 : 4 + (NUM_JOINTS - 1) * 3].reshape(len(data), NUM_JOINTS - 1, 3)
    joints = quaternion_apply(quaternion_conjugate(rotation)[:, None].expand(-1, NUM_JOINTS - 1, -1), joints)
    joints[..., [0, 2]] += root[:, None, [0, 2]]
    return torch.cat([root[:, None], joints], dim=1).numpy()
