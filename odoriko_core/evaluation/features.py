"""What the learned evaluators read: root-relative joints of a clip posed on one reference skeleton.

The paper's evaluators read root-relative 3D joint coordinates (appendix D). Its model outputs joint
positions; this project's outputs joint rotations, and forward kinematics through the body a clip was
generated for would hand the evaluator the very skeleton (bone lengths) it is asked to read the shape
from. So every clip, real or generated, is posed on one reference skeleton (the neutral body at β = 0):
what is left for an evaluator is how the body moves, never how long its bones are.

Per frame, 67 numbers: the representation's root channels [r_z, ṙ_x, ṙ_y, α̇] (pelvis height, the
pelvis's ground-plane step in the heading frame, the heading's change), then joints 1..21 relative to
the pelvis in the heading frame.
"""

from __future__ import annotations

import numpy as np
import torch

from odoriko_core.body import BodyModel
from odoriko_core.motion import MotionClip
from odoriko_core.motion.representation import ROOT_DIMS, encode
from odoriko_core.rotations import axis_angle_to_matrix, heading_angle, rotation_about_z

__all__ = ["EVALUATION_FEATURE_DIM", "ReferenceSkeleton", "evaluation_features", "reference_joints"]

NUM_JOINTS = 22
EVALUATION_FEATURE_DIM = ROOT_DIMS + (NUM_JOINTS - 1) * 3


class ReferenceSkeleton:
    """The neutral body at β = 0, which poses every clip, and each gender's body for the root channels."""

    def __init__(self, *, smpl_dir: str | None = None) -> None:
        self.bodies = {gender: BodyModel.load(gender, smpl_dir=smpl_dir) for gender in ("female", "male", "neutral")}

    @property
    def body_model_id(self) -> str:
        return self.bodies["neutral"].body_model_id


def reference_joints(clip: MotionClip, skeleton: ReferenceSkeleton) -> np.ndarray:
    """(T, 22, 3) world joints of the clip's rotations and translation on the neutral β = 0 skeleton."""
    joints = skeleton.bodies["neutral"].joints(
        global_orient=clip.global_orient[:, None], body_pose=clip.body_pose, transl=clip.transl
    )
    return joints[:, :NUM_JOINTS].numpy()


def evaluation_features(clip: MotionClip, skeleton: ReferenceSkeleton) -> np.ndarray:
    """(T, 67) float32 evaluator input of one clip (see the module docstring)."""
    root = encode(clip, skeleton.bodies[clip.shape.gender])[0][:, :ROOT_DIMS]
    joints = torch.as_tensor(reference_joints(clip, skeleton))
    heading = heading_angle(axis_angle_to_matrix(torch.as_tensor(clip.global_orient)))
    relative = torch.einsum("tij,tkj->tki", rotation_about_z(-heading), joints[:, 1:] - joints[:, :1])
    return torch.cat([root, relative.flatten(1)], dim=1).to(torch.float32).numpy()
