"""The paper's per-frame motion vector (Sec. 3.1): 136 = [r_z, ṙ_x, ṙ_y, α̇] + 22 × 6D.

- r_z: pelvis height above the ground (world z).
- ṙ_x, ṙ_y: pelvis ground-plane displacement to the next frame (metres per frame), expressed in the
  body's heading frame at this frame, so the vector does not depend on where the body stands or faces.
- α̇: change of heading to the next frame (radians per frame). The last frame repeats the previous
  frame's velocities; they are never integrated.
- 22 × 6D: the root orientation with its heading removed, then SMPL body joints 1..21 (local).

The estimation variant (142) appends the 6D camera-aligned root orientation (R_camera · R_root), which
carries what the heading-free vector discards: how the body is oriented relative to the camera.

Decoding integrates the velocities from a `RootStart` (position and heading of the first frame), so a
clip survives encode → decode exactly up to that rigid ground-plane transform; canonical clips start
at the origin facing +y, so they survive it exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from odoriko_core.body.model import BodyModel
from odoriko_core.body.shape import Shape
from odoriko_core.motion.clip import MOTION_FPS, MotionClip
from odoriko_core.motion.kinematics import transform_ground_plane
from odoriko_core.rotations import (
    axis_angle_to_matrix,
    matrix_to_axis_angle,
    matrix_to_rot6d,
    remove_heading,
    rot6d_to_matrix,
    rotation_about_z,
    wrap_angle,
)
from odoriko_core.skeleton import NUM_BODY_JOINTS

ROOT_DIMS = 4
MOTION_DIM = ROOT_DIMS + (NUM_BODY_JOINTS + 1) * 6  # 136
ESTIMATION_MOTION_DIM = MOTION_DIM + 6  # 142

# Feature slices, for code that reads parts of the vector (losses, metrics, the studio's overlays).
ROOT_HEIGHT = slice(0, 1)
ROOT_PLANAR_VELOCITY = slice(1, 3)
ROOT_YAW_VELOCITY = slice(3, 4)
ROOT_ROT6D = slice(4, 10)
BODY_ROT6D = slice(10, MOTION_DIM)
CAMERA_ROOT_ROT6D = slice(MOTION_DIM, ESTIMATION_MOTION_DIM)


@dataclass(frozen=True)
class RootStart:
    """Where decoding starts: the first frame's pelvis position on the ground plane and its heading."""

    x: float = 0.0
    y: float = 0.0
    heading: float = 0.0


def _pelvis_rest(body: BodyModel, shape: Shape) -> torch.Tensor:
    if body.gender != shape.gender:
        raise ValueError(f"shape is {shape.gender} but the body model is {body.gender}")
    return body.rest_joints(shape.betas_array())[0, 0]


def encode(clip: MotionClip, body: BodyModel) -> tuple[torch.Tensor, RootStart]:
    """(T, 136) float64 features and the start needed to place the decoded clip back where it was."""
    if clip.num_frames < 2:
        raise ValueError("a clip needs at least 2 frames to have velocities")
    pelvis = torch.as_tensor(clip.transl) + _pelvis_rest(body, clip.shape)
    root = axis_angle_to_matrix(torch.as_tensor(clip.global_orient))
    root_local, heading = remove_heading(root)

    to_heading_frame = rotation_about_z(-heading[:-1])
    planar_step = torch.einsum("tij,tj->ti", to_heading_frame, pelvis[1:] - pelvis[:-1])[:, :2]
    yaw_step = wrap_angle(heading[1:] - heading[:-1])[:, None]
    velocities = torch.cat((planar_step, yaw_step), dim=-1)
    velocities = torch.cat((velocities, velocities[-1:]), dim=0)

    body_rot6d = matrix_to_rot6d(axis_angle_to_matrix(torch.as_tensor(clip.body_pose))).reshape(clip.num_frames, -1)
    features = torch.cat((pelvis[:, 2:3], velocities, matrix_to_rot6d(root_local), body_rot6d), dim=-1)
    start = RootStart(x=float(pelvis[0, 0]), y=float(pelvis[0, 1]), heading=float(heading[0]))
    return features, start


def decode(
    features: torch.Tensor,
    *,
    shape: Shape,
    body: BodyModel,
    start: RootStart = RootStart(),
    fps: float = MOTION_FPS,
    metadata: dict[str, str] | None = None,
) -> MotionClip:
    """Integrate (T, 136) or (T, 142) features into a `MotionClip`; extra estimation dims are ignored."""
    features = torch.as_tensor(features, dtype=torch.float64)
    if features.ndim != 2 or features.shape[1] not in (MOTION_DIM, ESTIMATION_MOTION_DIM):
        raise ValueError(
            f"features must be (T, {MOTION_DIM}) or (T, {ESTIMATION_MOTION_DIM}), got {tuple(features.shape)}"
        )
    if not torch.all(torch.isfinite(features)):
        raise ValueError("features contain NaN or infinity")
    frames = features.shape[0]
    yaw_steps = features[:-1, ROOT_YAW_VELOCITY.start]
    heading = start.heading + torch.cat((torch.zeros(1, dtype=torch.float64), torch.cumsum(yaw_steps, 0)))
    from_heading_frame = rotation_about_z(heading)
    planar_world = torch.einsum("tij,tj->ti", from_heading_frame[:-1, :2, :2], features[:-1, ROOT_PLANAR_VELOCITY])
    planar = torch.tensor([start.x, start.y], dtype=torch.float64) + torch.cat(
        (torch.zeros(1, 2, dtype=torch.float64), torch.cumsum(planar_world, 0))
    )
    pelvis = torch.cat((planar, features[:, ROOT_HEIGHT]), dim=-1)
    root = from_heading_frame @ rot6d_to_matrix(features[:, ROOT_ROT6D])
    body_pose = matrix_to_axis_angle(rot6d_to_matrix(features[:, BODY_ROT6D].reshape(frames, NUM_BODY_JOINTS, 6)))
    return MotionClip(
        global_orient=matrix_to_axis_angle(root).numpy(),
        body_pose=body_pose.numpy(),
        transl=(pelvis - _pelvis_rest(body, shape)).numpy(),
        shape=shape,
        fps=fps,
        metadata=metadata or {},
    )


def append_camera_root(
    features: torch.Tensor, clip: MotionClip, camera_rotation: torch.Tensor | np.ndarray
) -> torch.Tensor:
    """The 142-d estimation vector: features plus 6D of R_camera · R_root (world → camera, (3,3) or (T,3,3))."""
    camera = torch.as_tensor(camera_rotation, dtype=features.dtype)
    if camera.shape not in ((3, 3), (clip.num_frames, 3, 3)):
        raise ValueError(f"camera_rotation must be (3, 3) or ({clip.num_frames}, 3, 3), got {tuple(camera.shape)}")
    root = axis_angle_to_matrix(torch.as_tensor(clip.global_orient, dtype=features.dtype))
    return torch.cat((features, matrix_to_rot6d(camera @ root)), dim=-1)


def canonicalize(clip: MotionClip, body: BodyModel) -> MotionClip:
    """Move the clip on the ground plane so it starts at the origin facing +y (heading 0)."""
    _, start = encode(clip, body)
    turn = rotation_about_z(torch.tensor(-start.heading, dtype=torch.float64))[:2, :2]
    offset = -(turn @ torch.tensor([start.x, start.y], dtype=torch.float64))
    return transform_ground_plane(clip, body, yaw=-start.heading, offset_xy=(float(offset[0]), float(offset[1])))
