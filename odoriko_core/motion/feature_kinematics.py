"""Joint motion read straight off batches of 136-d features, differentiably, for training losses.

`decode` integrates the root over a whole clip into a `MotionClip`, in float64 and one clip at a time,
which a loss cannot use. A joint's step to the next frame needs none of that integration: expressed in
the heading frame of its own frame, it is the root's stored step plus the change of the joint's offset
from the pelvis, both already local. So the functions here are pure tensor maps over (B, T, 136), like
smplx's `lbs.py`, and a body enters only as its rest joints.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch
from smplx.lbs import batch_rigid_transform
from torch import Tensor

from odoriko_core.body.model import BodyModel
from odoriko_core.body.shape import NUM_BETAS
from odoriko_core.motion.representation import (
    BODY_ROT6D,
    MOTION_DIM,
    ROOT_HEIGHT,
    ROOT_PLANAR_VELOCITY,
    ROOT_ROT6D,
    ROOT_YAW_VELOCITY,
)
from odoriko_core.rotations import rot6d_to_matrix, rotation_about_z
from odoriko_core.skeleton import NUM_BODY_JOINTS, SMPL_PARENTS

MOTION_JOINTS = NUM_BODY_JOINTS + 1
"""The pelvis and the 21 body joints: the joints the representation poses."""

__all__ = ["MOTION_JOINTS", "RestJointBasis", "joint_offsets", "joint_steps"]


@dataclass(frozen=True)
class RestJointBasis:
    """Rest joints of any shape of a set of bodies, as a linear map of β: one (22, 3) template and one
    (22, 3, 10) set of directions per body, indexed by the model's gender index.

    SMPL's rest joints are J_regressor · (v_template + shapedirs · β), linear in β, so a batch of bodies
    costs one small product instead of a regression over every vertex."""

    template: Tensor  # (G, 22, 3)
    directions: Tensor  # (G, 22, 3, 10)

    @classmethod
    def of(cls, bodies: Sequence[BodyModel]) -> RestJointBasis:
        """`bodies[g]` is the body of gender index g."""
        unit_shapes = torch.cat((torch.zeros(1, NUM_BETAS), torch.eye(NUM_BETAS)))
        templates, directions = [], []
        for body in bodies:
            joints = body.rest_joints(unit_shapes)[:, :MOTION_JOINTS].float()
            templates.append(joints[0])
            directions.append((joints[1:] - joints[0]).permute(1, 2, 0))
        return cls(template=torch.stack(templates), directions=torch.stack(directions))

    def to(self, device: torch.device | str) -> RestJointBasis:
        return RestJointBasis(template=self.template.to(device), directions=self.directions.to(device))

    def __call__(self, gender: Tensor, betas: Tensor) -> Tensor:
        """(B, 22, 3) rest joints of B bodies: (B,) gender indices and (B, 10) β."""
        return self.template[gender] + torch.einsum("bjck,bk->bjc", self.directions[gender], betas.float())


def joint_offsets(features: Tensor, rest_joints: Tensor) -> Tensor:
    """(B, T, 22, 3) joint positions relative to the pelvis, in each frame's heading frame (metres).

    features: (B, T, ≥136) raw (not normalised); rest_joints: (B, 22, 3) of each row's body."""
    if features.shape[-1] < MOTION_DIM or rest_joints.shape[-2:] != (MOTION_JOINTS, 3):
        raise ValueError(f"need (B, T, {MOTION_DIM}) features and (B, {MOTION_JOINTS}, 3) rest joints")
    batch, frames = features.shape[:2]
    rotations = torch.cat(
        (
            rot6d_to_matrix(features[..., ROOT_ROT6D])[:, :, None],
            rot6d_to_matrix(features[..., BODY_ROT6D].reshape(batch, frames, NUM_BODY_JOINTS, 6)),
        ),
        dim=2,
    )
    rest = rest_joints[:, None].expand(batch, frames, MOTION_JOINTS, 3).reshape(-1, MOTION_JOINTS, 3)
    parents = torch.tensor(SMPL_PARENTS[:MOTION_JOINTS])
    posed, _ = batch_rigid_transform(
        rotations.reshape(-1, MOTION_JOINTS, 3, 3), rest.to(rotations.dtype), parents, dtype=rotations.dtype
    )
    return (posed - posed[:, :1]).reshape(batch, frames, MOTION_JOINTS, 3)


def joint_steps(features: Tensor, rest_joints: Tensor) -> Tensor:
    """(B, T − 1, 22, 3) each joint's world displacement to the next frame, in this frame's heading frame.

    The pelvis moves by the stored planar step and the change of its height; a joint adds the change of
    its offset, the next frame's turned by the stored change of heading."""
    offsets = joint_offsets(features, rest_joints)
    pelvis_step = torch.cat(
        (
            features[:, :-1, ROOT_PLANAR_VELOCITY],
            features[:, 1:, ROOT_HEIGHT] - features[:, :-1, ROOT_HEIGHT],
        ),
        dim=-1,
    )
    turn = rotation_about_z(features[:, :-1, ROOT_YAW_VELOCITY.start])  # (B, T − 1, 3, 3)
    turned_next = torch.einsum("btij,btkj->btki", turn, offsets[:, 1:])
    return pelvis_step[:, :, None] + turned_next - offsets[:, :-1]
