"""BVH: the 24-joint SMPL skeleton with the clip's own bone lengths, for Blender, MotionBuilder, Maya.

Conventions (stated here and in docs/export.md; the file itself carries only the provenance line after
HIERARCHY, which importers read past): y up, the body facing +z at heading 0 (the frame of `placement.py`); centimetres;
OFFSETs are the shaped rest-pose bone vectors, so a tall body has long bones; the root's OFFSET is zero
and its position channels carry the pelvis position; rotations are intrinsic Y-X-Z Euler angles in
degrees (R = Ry · Rx · Rz, the channel order), with yaw outermost so that turning never meets gimbal
lock, made continuous over time so no curve jumps by 360°; one frame per clip frame at the clip's rate.
End Sites sit at the farthest skinned vertex along the last bone (toe tip, top of head, fingertips).
"""

from __future__ import annotations

import numpy as np
import torch

from odoriko_core.body.model import BodyModel
from odoriko_core.export.placement import WORLD_TO_Y_UP
from odoriko_core.export.provenance import BVH_COMMENT, provenance_json
from odoriko_core.export.skeletons import preset, root_tracks
from odoriko_core.motion.clip import MotionClip
from odoriko_core.rotations import axis_angle_to_matrix
from odoriko_core.skeleton import SMPL_JOINT_NAMES, SMPL_PARENTS

CENTIMETRES_PER_METRE = 100.0
ROTATION_CHANNELS = ("Yrotation", "Xrotation", "Zrotation")
_CHILDREN = {joint: [c for c, p in enumerate(SMPL_PARENTS) if p == joint] for joint in range(len(SMPL_PARENTS))}


def hierarchy_order(joint: int = 0) -> list[int]:
    """Joints depth first, children in SMPL index order: the order of the channels in each MOTION line."""
    return [joint] + [descendant for child in _CHILDREN[joint] for descendant in hierarchy_order(child)]


def euler_yxz(matrices: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> (..., 3) angles (y, x, z) in radians with R = Ry(y) · Rx(x) · Rz(z)."""
    m = matrices
    cos_x = np.hypot(m[..., 1, 0], m[..., 1, 1])
    x = np.arctan2(-m[..., 1, 2], cos_x)
    locked = cos_x < 1e-12  # x = ±90°: only y ± z is defined; put it all in y
    y = np.where(locked, np.arctan2(-m[..., 2, 0], m[..., 0, 0]), np.arctan2(m[..., 0, 2], m[..., 2, 2]))
    z = np.where(locked, 0.0, np.arctan2(m[..., 1, 0], m[..., 1, 1]))
    return np.stack((y, x, z), axis=-1)


def continuous_euler(angles: np.ndarray) -> np.ndarray:
    """(T, J, 3) -> the same rotations with each frame's angles chosen closest to the previous frame's.

    Every rotation has two Euler triples, (y, x, z) and (y + π, π − x, z + π), each up to multiples of 2π.
    """
    result = angles.copy()
    for frame in range(1, len(angles)):
        previous = result[frame - 1]
        y, x, z = np.moveaxis(angles[frame], -1, 0)
        candidates = np.stack((angles[frame], np.stack((y + np.pi, np.pi - x, z + np.pi), axis=-1)))
        candidates = previous + (candidates - previous + np.pi) % (2 * np.pi) - np.pi
        distance = np.abs(candidates - previous).sum(-1)
        result[frame] = candidates[distance.argmin(0), np.arange(angles.shape[1])]
    return result


def _end_sites(body: BodyModel, betas: np.ndarray, rest: np.ndarray) -> dict[int, np.ndarray]:
    """Leaf joint -> End Site offset: to the farthest vertex skinned mostly to it, along its bone."""
    vertices = body.shaped_vertices(betas)[0].numpy()
    owner = body.weights.numpy().argmax(1)
    sites = {}
    for leaf in (joint for joint, children in _CHILDREN.items() if not children):
        bone = rest[leaf] - rest[SMPL_PARENTS[leaf]]
        direction = bone / np.linalg.norm(bone)
        reach = ((vertices[owner == leaf] - rest[leaf]) @ direction).max(initial=0.0)
        sites[leaf] = direction * (reach if reach > 0 else 0.5 * np.linalg.norm(bone))
    return sites


def bvh_text(
    clip: MotionClip, body: BodyModel, *, metres: bool = False, skeleton: str = "smpl", in_place: bool = False
) -> str:
    """The clip on its own shaped skeleton as BVH text, in centimetres (the convention of most tools) or,
    with `metres`, in metres (what Blender's importer assumes, so the body comes in at its GLB size).
    `skeleton` names the bones after a retarget preset (`skeletons.PRESETS`), whose root bone on the
    floor carries the travel; `in_place` keeps the body where its motion began."""
    chosen = preset(skeleton)
    unit = 1.0 if metres else CENTIMETRES_PER_METRE
    betas = clip.shape.betas_array()
    rest = body.rest_joints(betas)[0].numpy()
    end_sites = _end_sites(body, betas, rest)
    order = hierarchy_order()
    pelvis = (clip.transl + rest[0]) @ WORLD_TO_Y_UP.T  # (T, 3) y-up
    floor, height = root_tracks(pelvis, in_place=in_place)
    rooted = chosen.root is not None
    position_channels = ("Xposition", "Yposition", "Zposition")

    lines = ["HIERARCHY", BVH_COMMENT + provenance_json([clip])]
    if rooted:
        lines += [f"ROOT {chosen.root}", "{", "\tOFFSET 0.000000 0.000000 0.000000"]
        lines.append(f"\tCHANNELS 6 {' '.join(position_channels + ROTATION_CHANNELS)}")

    def write_joint(joint: int, depth: int) -> None:
        indent = "\t" * depth
        if joint == 0:  # under a floor root, the pelvis stands at its rest height above it
            offset = rest[0] * (0.0, 1.0, 0.0) if rooted else np.zeros(3)
        else:
            offset = rest[joint] - rest[SMPL_PARENTS[joint]]
        channels = position_channels * (joint == 0) + ROTATION_CHANNELS
        lines.append(f"{indent}{'ROOT' if joint == 0 and not rooted else 'JOINT'} {chosen.bones[joint]}")
        lines.append(f"{indent}{{")
        lines.append(f"{indent}\tOFFSET {_numbers(offset * unit)}")
        lines.append(f"{indent}\tCHANNELS {len(channels)} {' '.join(channels)}")
        for child in _CHILDREN[joint]:
            write_joint(child, depth + 1)
        if joint in end_sites:
            lines.extend((f"{indent}\tEnd Site", f"{indent}\t{{"))
            lines.append(f"{indent}\t\tOFFSET {_numbers(end_sites[joint] * unit)}")
            lines.append(f"{indent}\t}}")
        lines.append(f"{indent}}}")

    write_joint(0, int(rooted))
    if rooted:
        lines.append("}")

    frames = clip.num_frames
    local = np.tile(np.eye(3), (frames, len(SMPL_JOINT_NAMES), 1, 1))
    local[:, 0] = WORLD_TO_Y_UP @ axis_angle_to_matrix(torch.as_tensor(clip.global_orient)).numpy()
    local[:, 1:22] = axis_angle_to_matrix(torch.as_tensor(clip.body_pose)).numpy()
    degrees = np.degrees(continuous_euler(euler_yxz(local)))
    # Position channels hold the joint's whole local position (the convention of BVH readers).
    root_values = np.concatenate((floor * unit, np.zeros((frames, 3))), axis=1)
    pelvis_position = (height if rooted else floor + height) * unit
    lines.extend(("MOTION", f"Frames: {frames}", f"Frame Time: {1.0 / clip.fps:.8f}"))
    for frame in range(frames):
        values = np.concatenate((pelvis_position[frame], degrees[frame, order].reshape(-1)))
        lines.append(_numbers(np.concatenate((root_values[frame], values)) if rooted else values))
    return "\n".join(lines) + "\n"


def _numbers(values: np.ndarray) -> str:
    return " ".join(f"{value:.6f}" for value in values)
