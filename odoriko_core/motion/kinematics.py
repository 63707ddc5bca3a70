"""Forward kinematics and ground-plane placement of whole clips, for any shape."""

from __future__ import annotations

import numpy as np
import torch

from odoriko_core.body.model import BodyModel
from odoriko_core.motion.clip import MotionClip
from odoriko_core.rotations import axis_angle_to_matrix, matrix_to_axis_angle, rotation_about_z


def _check_body(clip: MotionClip, body: BodyModel) -> None:
    if body.gender != clip.shape.gender:
        raise ValueError(f"clip is {clip.shape.gender} but the body model is {body.gender}")


def clip_joints(clip: MotionClip, body: BodyModel) -> torch.Tensor:
    """(T, 24, 3) world joint positions; the first 22 are HumanML3D's skeleton.

    Root orientations go to the body as (T, 1, 3), here and below: the (3, 3) array of a 3-frame clip
    would otherwise read as one rotation matrix."""
    _check_body(clip, body)
    return body.joints(
        global_orient=clip.global_orient[:, None],
        body_pose=clip.body_pose,
        betas=np.tile(clip.shape.betas_array(), (clip.num_frames, 1)),
        transl=clip.transl,
    )


def clip_vertices(clip: MotionClip, body: BodyModel) -> torch.Tensor:
    """(T, V, 3) skinned vertices."""
    _check_body(clip, body)
    return body.forward(
        global_orient=clip.global_orient[:, None],
        body_pose=clip.body_pose,
        betas=np.tile(clip.shape.betas_array(), (clip.num_frames, 1)),
        transl=clip.transl,
    ).vertices


def ground(clip: MotionClip, body: BodyModel, *, over: str = "all_frames") -> MotionClip:
    """Shift the clip vertically so the lowest mesh vertex touches z = 0 (`BodyModel.lowest_height`).

    `over="first_frame"` grounds the first frame (the body starts standing on the floor); `"all_frames"`
    grounds the lowest point of the whole clip. Either way it is one constant offset, so jumps keep
    their height.
    """
    if over not in ("first_frame", "all_frames"):
        raise ValueError(f"over must be 'first_frame' or 'all_frames', got {over!r}")
    _check_body(clip, body)
    source = clip.slice(0, 1) if over == "first_frame" else clip
    lowest = body.lowest_height(
        global_orient=source.global_orient[:, None],
        body_pose=source.body_pose,
        betas=np.tile(source.shape.betas_array(), (source.num_frames, 1)),
        transl=source.transl,
    )
    transl = clip.transl.copy()
    transl[:, 2] -= lowest
    return MotionClip(
        global_orient=clip.global_orient,
        body_pose=clip.body_pose,
        transl=transl,
        shape=clip.shape,
        fps=clip.fps,
        metadata=clip.metadata,
    )


def transform_ground_plane(
    clip: MotionClip, body: BodyModel, *, yaw: float, offset_xy: tuple[float, float]
) -> MotionClip:
    """Rotate the clip by `yaw` about the vertical through the origin, then move it by `offset_xy`.

    The rotation acts on the pelvis, not on SMPL's `transl`, because SMPL rotates the body about its
    shape-dependent rest pelvis.
    """
    _check_body(clip, body)
    pelvis_rest = body.rest_joints(clip.shape.betas_array())[0, 0]
    turn = rotation_about_z(torch.tensor(yaw, dtype=torch.float64))
    orient = turn @ axis_angle_to_matrix(torch.as_tensor(clip.global_orient))
    pelvis = torch.as_tensor(clip.transl) + pelvis_rest
    pelvis = pelvis @ turn.T + torch.tensor([*offset_xy, 0.0], dtype=torch.float64)
    return MotionClip(
        global_orient=matrix_to_axis_angle(orient).numpy(),
        body_pose=clip.body_pose,
        transl=(pelvis - pelvis_rest).numpy(),
        shape=clip.shape,
        fps=clip.fps,
        metadata=clip.metadata,
    )
