"""Contact-aware grounding and foot locking: generated and estimated motion put back on its feet.

A network's motion floats and slides by its own error: one constant offset (`ground`) puts the clip's
single lowest point on the floor and leaves every other frame hovering, and a planted foot drifts by
centimetres a frame. `clean_contacts` reads the contacts (`motion.contacts`) and then

1. moves each frame vertically so that its supporting foot stands on z = 0, the offset smoothed over a
   few frames so it never pops and interpolated straight across flight, which keeps a jump's arc;
2. holds each planted (flat) foot where it stands for its whole stance, by two-bone IK on the shaped
   skeleton's own legs (hip and knee turned, the foot's world orientation kept, nothing above the hips
   touched), the correction blended in and out over a few frames at each contact change and a target
   out of reach clamped to the straight leg, never stretched;
3. raises any frame whose lowest vertex is still below the floor.

Pure functions on arrays and tensors, as `lbs.py` is: the pipeline decides when to call them.
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.ndimage import gaussian_filter1d, maximum_filter1d
from smplx.lbs import batch_rigid_transform

from odoriko_core.body.model import BodyModel
from odoriko_core.motion.clip import MotionClip
from odoriko_core.motion.contacts import ANKLES, CONTACT_SPEED, TOES, FootContacts, foot_contacts, stances
from odoriko_core.motion.kinematics import _check_body
from odoriko_core.rotations import (
    axis_angle_to_matrix,
    matrix_to_axis_angle,
    quaternion_between,
    quaternion_to_matrix,
)
from odoriko_core.skeleton import SMPL_JOINT_NAMES

HIPS = tuple(SMPL_JOINT_NAMES.index(f"{side}_hip") for side in ("left", "right"))
KNEES = tuple(SMPL_JOINT_NAMES.index(f"{side}_knee") for side in ("left", "right"))

OFFSET_SIGMA = 1.5
"""frames: the vertical offset's smoothing, enough that a change of supporting foot never pops."""
LOCK_BLEND = 3
"""frames over which a foot's lock fades in before its stance and out after it."""
REACH = 0.9995
"""A leg never reaches past this share of thigh + shin: a straight knee has no direction to bend back."""


def support_offsets(contacts: FootContacts, *, sigma: float = OFFSET_SIGMA) -> np.ndarray:
    """(T,) vertical offset that puts each frame's lower foot on z = 0, straight across flight, smoothed."""
    target = -contacts.support_height
    ground = np.flatnonzero(~contacts.flight)
    if len(ground) == 0:  # a clip that never touches down keeps its lowest point on the floor
        return np.full(len(target), float(target.max()))
    frames = np.arange(len(target))
    target = np.interp(frames, ground, target[ground])
    return gaussian_filter1d(target, sigma, mode="nearest") if sigma > 0 else target


def lock_weights(contact: np.ndarray, flight: np.ndarray, *, blend: int = LOCK_BLEND) -> tuple[np.ndarray, np.ndarray]:
    """For one foot: (T,) weight of its lock (1 in a stance, fading to 0 over `blend` frames beside it,
    0 in flight) and (T,) the stance each frame is locked to (-1 for none)."""
    frames = len(contact)
    weight, owner = np.zeros(frames), np.full(frames, -1)
    for number, (start, stop) in enumerate(stances(contact, min_frames=1)):
        for frame in range(max(start - blend, 0), min(stop + blend, frames)):
            distance = start - frame if frame < start else frame - stop + 1 if frame >= stop else 0
            value = 1.0 - distance / (blend + 1)
            if value > weight[frame]:
                weight[frame], owner[frame] = value, number
    weight[flight] = 0.0
    return weight, owner


def _rotation_about(axis: torch.Tensor, angle: torch.Tensor) -> torch.Tensor:
    return axis_angle_to_matrix(axis * angle[:, None])


def two_bone_ik(
    hip: torch.Tensor,
    knee: torch.Tensor,
    ankle: torch.Tensor,
    target: torch.Tensor,
    knee_axis: torch.Tensor,
) -> tuple[torch.Tensor, torch.Tensor]:
    """World rotations (R_swing, R_bend), (N, 3, 3) each, that bring the ankle to `target`: bend the knee
    about its hinge to the distance the target asks (clamped to the leg's reach), then swing the whole
    leg about the hip onto the target. The thigh's new world rotation is R_swing·R_thigh and the shin's
    R_swing·R_bend·R_shin. `knee_axis` is the hinge to use where the leg is straight and has none."""
    thigh, shin = knee - hip, ankle - knee
    a, b = thigh.norm(dim=-1), shin.norm(dim=-1)
    wanted = target - hip
    reach = wanted.norm(dim=-1).clamp((a - b).abs() + 1e-6, (a + b) * REACH)
    cosine = ((a**2 + b**2 - reach**2) / (2 * a * b)).clamp(-1.0, 1.0)
    interior = torch.nn.functional.cosine_similarity(-thigh, shin, dim=-1).clamp(-1.0, 1.0)
    hinge = torch.linalg.cross(thigh, shin)
    straight = hinge.norm(dim=-1) < 1e-6 * a * b
    hinge = torch.where(straight[:, None], knee_axis, hinge)
    hinge = hinge / hinge.norm(dim=-1, keepdim=True)
    bend = _rotation_about(hinge, torch.arccos(interior) - torch.arccos(cosine))
    new_ankle = knee + (bend @ shin[..., None])[..., 0]
    aim = wanted / wanted.norm(dim=-1, keepdim=True).clamp_min(1e-12) * reach[:, None]
    swing = quaternion_to_matrix(quaternion_between(new_ankle - hip, aim))
    return swing, bend


def lock_feet(clip: MotionClip, body: BodyModel, contacts: FootContacts, *, blend: int = LOCK_BLEND) -> MotionClip:
    """Hold each planted foot at one floor point over its stance (its middle's median there), by IK."""
    _check_body(clip, body)
    frames = clip.num_frames
    local = torch.cat(
        (
            axis_angle_to_matrix(torch.as_tensor(clip.global_orient, dtype=torch.float64))[:, None],
            axis_angle_to_matrix(torch.as_tensor(clip.body_pose, dtype=torch.float64)),
        ),
        dim=1,
    )
    full = torch.cat((local, torch.eye(3, dtype=torch.float64).expand(frames, 2, 3, 3)), dim=1)
    rest = body.rest_joints(clip.shape.betas_array()).expand(frames, -1, -1)
    positions, transforms = batch_rigid_transform(full, rest, body.parents, dtype=torch.float64)
    positions = positions + torch.as_tensor(clip.transl, dtype=torch.float64)[:, None]
    world = transforms[:, :, :3, :3]
    body_pose = local[:, 1:22].clone()
    for side in range(2):
        hip_joint, knee_joint, ankle_joint = HIPS[side], KNEES[side], ANKLES[side]
        weight, owner = lock_weights(contacts.flat[:, side], contacts.flight, blend=blend)
        active = np.flatnonzero(weight > 0)
        if len(active) == 0:
            continue
        # The foot's middle (between ankle and toe base) is what stays put; its pull moves the ankle, and the
        # foot keeps its world orientation, so the whole foot moves with it.
        middle = ((positions[:, ankle_joint, :2] + positions[:, TOES[side], :2]) / 2).numpy()
        anchors = np.stack([np.median(middle[a:b], axis=0) for a, b in stances(contacts.flat[:, side], min_frames=1)])
        target = positions[active, ankle_joint].clone()
        pull = torch.as_tensor(weight[active][:, None] * (anchors[owner[active]] - middle[active]))
        target[:, :2] += pull
        swing, bend = two_bone_ik(
            positions[active, hip_joint],
            positions[active, knee_joint],
            positions[active, ankle_joint],
            target,
            world[active, knee_joint, :, 0],
        )
        thigh = swing @ world[active, hip_joint]
        shin = swing @ bend @ world[active, knee_joint]
        pelvis = world[active, 0]
        body_pose[active, hip_joint - 1] = pelvis.transpose(-1, -2) @ thigh
        body_pose[active, knee_joint - 1] = thigh.transpose(-1, -2) @ shin
        body_pose[active, ankle_joint - 1] = shin.transpose(-1, -2) @ world[active, ankle_joint]
    legs = [joint - 1 for joint in (*HIPS, *KNEES, *ANKLES)]
    axis_angles = clip.body_pose.copy()  # joints the IK did not turn keep their exact values
    axis_angles[:, legs] = matrix_to_axis_angle(body_pose[:, legs]).numpy()
    return MotionClip(
        global_orient=clip.global_orient,
        body_pose=axis_angles,
        transl=clip.transl,
        shape=clip.shape,
        fps=clip.fps,
        metadata=clip.metadata,
    )


def lowest_heights(clip: MotionClip, body: BodyModel) -> np.ndarray:
    """(T,) each frame's lowest vertex, read on the support vertices (`BodyModel.support_vertex_ids`)."""
    return (
        body.vertex_heights(
            global_orient=clip.global_orient[:, None],
            body_pose=clip.body_pose,
            betas=clip.shape.betas_array()[None],
            transl=clip.transl,
            vertex_ids=body.support_vertex_ids,
        )
        .min(dim=1)
        .values.double()
        .numpy()
    )


def lifted(clip: MotionClip, offset: np.ndarray) -> MotionClip:
    """The clip moved up by `offset` (T,) metres, frame by frame: grounding changes the root alone."""
    transl = clip.transl.copy()
    transl[:, 2] += offset
    return MotionClip(clip.global_orient, clip.body_pose, transl, clip.shape, fps=clip.fps, metadata=clip.metadata)


def clean_contacts(clip: MotionClip, body: BodyModel, *, contact_speed: float = CONTACT_SPEED) -> MotionClip:
    """Ground each frame on its supporting foot, lock planted feet, and keep every vertex above the floor.
    A foot faster than `contact_speed` (m/frame) is swinging and left as it is."""
    contacts = foot_contacts(clip, body, speed_limit=contact_speed)
    locked = lock_feet(lifted(clip, support_offsets(contacts)), body, contacts)
    below = np.maximum(-lowest_heights(locked, body), 0.0)
    if below.any():  # a hand or knee under the floor: lift those frames, eased in and out
        lift = np.maximum(below, gaussian_filter1d(maximum_filter1d(below, size=5), 1.0, mode="nearest"))
        locked = lifted(locked, lift)
    return locked
