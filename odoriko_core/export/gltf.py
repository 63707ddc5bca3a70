"""Animated skinned GLB (glTF 2.0 binary): the shaped body mesh with its skeleton, for Blender, Unity,
Unreal, three.js and every glTF viewer.

Each body is one skinned mesh whose rest pose is its shaped T-pose, with a skin of 24 joint nodes
(hierarchy = SMPL parents, translations = shaped rest offsets, no rest rotation), inverse bind matrices
from that rest pose, and the top 4 of SMPL's skinning weights per vertex, renormalised. One animation
holds a rotation channel per joint (xyzw quaternions) and the root's translation for every body. Data are
converted to y-up (see `placement.py`: world (X, Y, Z) -> (−X, Z, Y), the body facing +z at heading 0),
not wrapped in a rotated node, so the joint hierarchy is exactly SMPL's. A comparison puts its bodies
side by side, each offset baked into its mesh, rest pose and root track. SMPL's pose-corrective blend
shapes are not exported (glTF skinning is plain LBS), so elbows and knees crease a little more than in
the studio.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pygltflib
import torch
import trimesh

from odoriko_core.body.model import BodyModel
from odoriko_core.export.names import shape_name
from odoriko_core.export.placement import WORLD_TO_Y_UP, Colour, body_colours, to_y_up
from odoriko_core.export.provenance import provenance_record
from odoriko_core.export.skeletons import SkeletonPreset, preset, root_tracks
from odoriko_core.motion.clip import MotionClip
from odoriko_core.rotations import axis_angle_to_matrix, matrix_to_quaternion
from odoriko_core.skeleton import NUM_SMPL_JOINTS, SMPL_PARENTS

INFLUENCES_PER_VERTEX = 4

_ACCESSOR_TYPES = {1: pygltflib.SCALAR, 3: pygltflib.VEC3, 4: pygltflib.VEC4, 16: pygltflib.MAT4}
_COMPONENT_TYPES = {
    np.dtype(np.float32): pygltflib.FLOAT,
    np.dtype(np.uint8): pygltflib.UNSIGNED_BYTE,
    np.dtype(np.uint16): pygltflib.UNSIGNED_SHORT,
    np.dtype(np.uint32): pygltflib.UNSIGNED_INT,
}


class _Blob:
    """The binary chunk and its views/accessors, each view 4-byte aligned as glTF requires."""

    def __init__(self, gltf: pygltflib.GLTF2) -> None:
        self.gltf = gltf
        self.data = bytearray()

    def accessor(self, array: np.ndarray, *, target: int | None = None, bounds: bool = False) -> int:
        """Store `array` (N, k) or (N,) and return its accessor index; `bounds` adds the min/max glTF needs."""
        array = np.ascontiguousarray(array)
        rows = array.reshape(len(array), -1)
        self.data.extend(b"\0" * (-len(self.data) % 4))
        self.gltf.bufferViews.append(
            pygltflib.BufferView(buffer=0, byteOffset=len(self.data), byteLength=array.nbytes, target=target)
        )
        self.data.extend(array.tobytes())
        self.gltf.accessors.append(
            pygltflib.Accessor(
                bufferView=len(self.gltf.bufferViews) - 1,
                componentType=_COMPONENT_TYPES[array.dtype],
                count=len(array),
                type=_ACCESSOR_TYPES[rows.shape[1]],
                min=rows.min(0).tolist() if bounds else None,
                max=rows.max(0).tolist() if bounds else None,
            )
        )
        return len(self.gltf.accessors) - 1


def top_influences(weights: np.ndarray, *, count: int = INFLUENCES_PER_VERTEX) -> tuple[np.ndarray, np.ndarray]:
    """(V, J) LBS weights -> joint indices (V, count) uint8 and float32 weights summing to 1 in float32.

    Unused slots get weight 0 and joint 0; the largest weight absorbs the float32 rounding.
    """
    order = np.argsort(-weights, axis=1, kind="stable")[:, :count]
    kept = np.take_along_axis(weights, order, axis=1).clip(min=0.0)
    kept = (kept / kept.sum(1, keepdims=True)).astype(np.float32)
    kept[:, 0] = np.float32(1.0) - kept[:, 1:].sum(1, dtype=np.float32)
    joints = np.where(kept > 0, order, 0).astype(np.uint8)
    return joints, kept


def _srgb_to_linear(colour: np.ndarray) -> np.ndarray:
    """glTF colour factors are linear; the palette is in display (sRGB) values, as the MP4 uses them."""
    return np.where(colour <= 0.04045, colour / 12.92, ((colour + 0.055) / 1.055) ** 2.4)


def _quaternions_xyzw(matrices: np.ndarray) -> np.ndarray:
    """(T, J, 3, 3) -> (T, J, 4) xyzw, signs chosen so consecutive keys are on the same hemisphere."""
    wxyz = matrix_to_quaternion(torch.as_tensor(matrices)).numpy()
    for frame in range(1, len(wxyz)):
        flip = (wxyz[frame] * wxyz[frame - 1]).sum(-1) < 0
        wxyz[frame, flip] *= -1
    return np.concatenate((wxyz[..., 1:], wxyz[..., :1]), axis=-1)


def _add_body(
    gltf: pygltflib.GLTF2,
    blob: _Blob,
    animation: pygltflib.Animation,
    *,
    clip: MotionClip,
    body: BodyModel,
    offset: np.ndarray,
    colour: Colour,
    prefix: str,
    skeleton: SkeletonPreset,
    in_place: bool,
) -> None:
    """Append one body's material, mesh, joint nodes, skin and channels; `offset` (3,) is in the y-up frame.

    The joints and the mesh hang under one plain node per body: Blender's importer makes one armature per
    such node, where joints straight under the scene root would all merge into one armature."""
    betas = clip.shape.betas_array()
    rest = body.rest_joints(betas)[0].numpy() + offset  # the y-up frame is SMPL's rest frame
    vertices = body.shaped_vertices(betas)[0].numpy() + offset
    normals = trimesh.Trimesh(vertices, body.faces, process=False).vertex_normals
    joints, weights = top_influences(body.weights.numpy())
    index_type = np.uint16 if len(vertices) < 2**16 else np.uint32

    linear = _srgb_to_linear(np.array(colour) / 255.0).tolist()
    gltf.materials.append(
        pygltflib.Material(
            name=f"{prefix}skin",
            pbrMetallicRoughness=pygltflib.PbrMetallicRoughness(
                baseColorFactor=[*linear, 1.0], metallicFactor=0.0, roughnessFactor=0.8
            ),
        )
    )
    primitive = pygltflib.Primitive(
        attributes=pygltflib.Attributes(
            POSITION=blob.accessor(vertices.astype(np.float32), target=pygltflib.ARRAY_BUFFER, bounds=True),
            NORMAL=blob.accessor(normals.astype(np.float32), target=pygltflib.ARRAY_BUFFER),
            JOINTS_0=blob.accessor(joints, target=pygltflib.ARRAY_BUFFER),
            WEIGHTS_0=blob.accessor(weights, target=pygltflib.ARRAY_BUFFER),
        ),
        indices=blob.accessor(body.faces.reshape(-1).astype(index_type), target=pygltflib.ELEMENT_ARRAY_BUFFER),
        material=len(gltf.materials) - 1,
    )
    gltf.meshes.append(pygltflib.Mesh(name=f"{prefix}body", primitives=[primitive]))

    first_joint = len(gltf.nodes)
    for joint, parent in enumerate(SMPL_PARENTS):
        translation = rest[joint] - (rest[parent] if parent >= 0 else 0.0)
        children = [first_joint + child for child, p in enumerate(SMPL_PARENTS) if p == joint]
        gltf.nodes.append(
            pygltflib.Node(name=f"{prefix}{skeleton.bones[joint]}", translation=translation.tolist(), children=children)
        )
    joint_nodes, binds = list(range(first_joint, first_joint + NUM_SMPL_JOINTS)), rest
    top = first_joint
    if skeleton.root is not None:  # the floor root: last in the skin, so the vertices' joint indices hold
        root_rest = rest[0] * (1.0, 0.0, 1.0)
        gltf.nodes[first_joint].translation = (rest[0] - root_rest).tolist()
        top = len(gltf.nodes)
        gltf.nodes.append(
            pygltflib.Node(name=f"{prefix}{skeleton.root}", translation=root_rest.tolist(), children=[first_joint])
        )
        joint_nodes, binds = [*joint_nodes, top], np.concatenate((rest, root_rest[None]))
    inverse_bind = np.tile(np.eye(4, dtype=np.float32), (len(joint_nodes), 1, 1))
    inverse_bind[:, :3, 3] = -binds
    gltf.skins.append(
        pygltflib.Skin(
            name=f"{prefix}skeleton",
            joints=joint_nodes,
            skeleton=top,
            inverseBindMatrices=blob.accessor(inverse_bind.transpose(0, 2, 1).reshape(len(joint_nodes), 16)),
        )
    )
    gltf.nodes.append(
        pygltflib.Node(
            name=f"{prefix}{shape_name(clip.shape, names=body.data.beta_names)}_mesh",
            mesh=len(gltf.meshes) - 1,
            skin=len(gltf.skins) - 1,
            extras={
                "gender": clip.shape.gender,
                "betas": list(clip.shape.betas),
                "body_model": body.body_model_id,
                "metadata": dict(clip.metadata),
            },
        )
    )
    mesh_node = len(gltf.nodes) - 1
    armature = f"{prefix}{shape_name(clip.shape, names=body.data.beta_names)}"  # "b2_male_size_2.0"
    gltf.nodes.append(pygltflib.Node(name=armature, children=[top]))
    # The skinned mesh at the scene's root, beside its armature: its joints place it, and glTF ignores a
    # skinned mesh node's own transform (the validator warns of one under a parent, NODE_SKINNED_MESH_NON_ROOT).
    gltf.scenes[0].nodes.extend([len(gltf.nodes) - 1, mesh_node])

    frames = clip.num_frames
    local = np.tile(np.eye(3), (frames, NUM_SMPL_JOINTS, 1, 1))
    local[:, 0] = WORLD_TO_Y_UP @ axis_angle_to_matrix(torch.as_tensor(clip.global_orient)).numpy()
    local[:, 1:22] = axis_angle_to_matrix(torch.as_tensor(clip.body_pose)).numpy()
    rotations = _quaternions_xyzw(local).astype(np.float32)
    pelvis = to_y_up(clip.transl + rest[0] - offset) + offset
    floor, height = root_tracks(pelvis, in_place=in_place)
    times = blob.accessor((np.arange(frames) / clip.fps).astype(np.float32), bounds=True)

    def channel(node: int, path: str, values: np.ndarray) -> None:
        animation.samplers.append(pygltflib.AnimationSampler(input=times, output=blob.accessor(values)))
        animation.channels.append(
            pygltflib.AnimationChannel(
                sampler=len(animation.samplers) - 1, target=pygltflib.AnimationChannelTarget(node=node, path=path)
            )
        )

    if skeleton.root is not None:
        channel(top, "translation", np.ascontiguousarray(floor, dtype=np.float32))
        channel(first_joint, "translation", height.astype(np.float32))
    else:
        channel(first_joint, "translation", (floor + height).astype(np.float32))
    for joint in range(NUM_SMPL_JOINTS):
        channel(first_joint + joint, "rotation", np.ascontiguousarray(rotations[:, joint]))


def glb_bytes(
    clips: Sequence[MotionClip],
    bodies: Sequence[BodyModel],
    *,
    offsets: np.ndarray,
    colours: Sequence[Colour] = (),
    skeleton: str = "smpl",
    in_place: bool = False,
) -> bytes:
    """One scene with a skinned, animated body per clip; `offsets` (N, 3) are world-frame placements and
    `colours` their sRGB colours (default: the palette in turn). `skeleton` names the bones after a
    retarget preset (`skeletons.PRESETS`), whose root bone on the floor carries the travel; `in_place`
    keeps each body where its motion began."""
    chosen = preset(skeleton)
    gltf = pygltflib.GLTF2(
        asset=pygltflib.Asset(generator="odoriko_core.export.gltf", version="2.0", extras=provenance_record(clips)),
        scene=0,
        scenes=[pygltflib.Scene(name="odoriko", nodes=[], extras={"source_frame": "z-up world -> y-up (-X, Z, Y)"})],
    )
    blob = _Blob(gltf)
    animation = pygltflib.Animation(
        name=clips[0].metadata.get("prompt", "motion") or "motion", channels=[], samplers=[]
    )
    placed = zip(clips, bodies, to_y_up(offsets), body_colours(len(clips), colours), strict=True)
    for index, (clip, body, offset, colour) in enumerate(placed):
        prefix = f"b{index + 1}_" if len(clips) > 1 else ""
        _add_body(
            gltf,
            blob,
            animation,
            clip=clip,
            body=body,
            offset=offset,
            colour=colour,
            prefix=prefix,
            skeleton=chosen,
            in_place=in_place,
        )
    gltf.animations.append(animation)
    gltf.buffers.append(pygltflib.Buffer(byteLength=len(blob.data)))
    gltf.set_binary_blob(bytes(blob.data))
    return b"".join(gltf.save_to_bytes())
