"""`Rig`: one shaped body prepared for fast numpy kinematics — rest skeleton, sole and face vertices.

Generation poses each clip many times (contact solving, foot flattening, grounding, camera projection),
so it runs its own float64 forward kinematics and skins only the few vertices it needs, with the body
file's own arrays and SMPL's linear blend skinning. `BodyModel` stays the reference: the tests check
that both agree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from odoriko_core.body import BodyModel, Shape
from odoriko_core.body.files import BodyModelData
from odoriko_core.rotations import SMPL_REST_TO_WORLD
from odoriko_core.skeleton import NUM_SMPL_JOINTS, SMPL_PARENTS

REST_TO_WORLD = np.asarray(SMPL_REST_TO_WORLD, dtype=np.float64)
_FOOT_JOINTS = (7, 8, 10, 11)  # left/right ankle, left/right toe base
_FACE_LANDMARKS = ("nose", "reye", "leye", "rear", "lear")
_SOLE_BAND = 0.03  # m above the rest floor


@dataclass(frozen=True)
class SkinnedSubset:
    """What skinning a chosen set of vertices needs, cut down to the joints and pose-blend columns that move it."""

    vertex_ids: np.ndarray  # (K,)
    rest: np.ndarray  # (K, 3) shaped rest positions
    posedirs: np.ndarray  # (K, 3, P) the pose-blend columns with any effect on these vertices
    pose_columns: np.ndarray  # (P,) their indices into SMPL's 207 pose features
    joints: np.ndarray  # (M,) joints with skinning weight on these vertices
    weights: np.ndarray  # (K, M)


@dataclass(frozen=True)
class Pose:
    """Posed skeleton of a clip: world rotations and positions of all 24 joints."""

    rotations: np.ndarray  # (T, 24, 3, 3) global
    positions: np.ndarray  # (T, 24, 3)
    local: np.ndarray  # (T, 24, 3, 3) local (root: world orientation)


class Rig:
    """A body of one shape: rest joints (SMPL rest frame, y up) and the vertex subsets generation skins."""

    def __init__(self, body: BodyModel, shape: Shape) -> None:
        data = body.data
        betas = shape.betas_array()
        self.shape = shape
        self.body_model_id = body.body_model_id
        self.vertices = data.v_template + np.einsum("vck,k->vc", data.shapedirs, betas)
        self.joints = np.einsum("jv,vc->jc", data.J_regressor, self.vertices)
        self.faces = data.faces
        self.dominant_joint = np.argmax(data.weights, axis=1)
        self.parents = np.asarray(SMPL_PARENTS)
        self.offsets = self.joints - self.joints[np.maximum(self.parents, 0)]
        self.offsets[0] = 0.0
        self.floor_y = float(self.vertices[:, 1].min())
        foot_weight = data.weights[:, list(_FOOT_JOINTS)].sum(axis=1)
        # Only vertices near the sole can be the lowest point of a foot.
        sole = np.flatnonzero((foot_weight > 0.5) & (self.vertices[:, 1] < self.floor_y + _SOLE_BAND))
        self.sole = self._subset(data, sole)
        self.sole_side = np.where(self.vertices[sole, 0] > 0, 0, 1)  # 0 left, 1 right
        landmarks = data.landmark_vertex_ids
        self.face_names = tuple(name for name in _FACE_LANDMARKS if name in landmarks)
        self.face = self._subset(data, np.asarray([landmarks[name] for name in self.face_names], dtype=np.int64))

    def _subset(self, data: BodyModelData, ids: np.ndarray) -> SkinnedSubset:
        posedirs = data.posedirs[ids]
        columns = np.flatnonzero(np.abs(posedirs).max(axis=(0, 1)) > 0)
        joints = np.flatnonzero(data.weights[ids].max(axis=0) > 0)
        return SkinnedSubset(
            vertex_ids=ids,
            rest=self.vertices[ids],
            posedirs=posedirs[:, :, columns],
            pose_columns=columns,
            joints=joints,
            weights=data.weights[ids][:, joints],
        )

    def forward(self, local: np.ndarray, pelvis: np.ndarray) -> Pose:
        """Forward kinematics from (T, 22 or 24, 3, 3) local rotations (root = world) and (T, 3) pelvis positions."""
        frames = local.shape[0]
        if local.shape[1] < NUM_SMPL_JOINTS:
            hands = np.broadcast_to(np.eye(3), (frames, NUM_SMPL_JOINTS - local.shape[1], 3, 3))
            local = np.concatenate((local, hands), axis=1)
        rotations = np.empty_like(local)
        positions = np.empty((frames, NUM_SMPL_JOINTS, 3))
        rotations[:, 0] = local[:, 0]
        positions[:, 0] = pelvis
        for joint in range(1, NUM_SMPL_JOINTS):
            parent = self.parents[joint]
            rotations[:, joint] = np.einsum("tij,tjk->tik", rotations[:, parent], local[:, joint])
            positions[:, joint] = positions[:, parent] + np.einsum(
                "tij,j->ti", rotations[:, parent], self.offsets[joint]
            )
        return Pose(rotations=rotations, positions=positions, local=local)

    def skin(self, pose: Pose, subset: SkinnedSubset) -> np.ndarray:
        """(T, K, 3) world positions of a vertex subset: SMPL's LBS with pose blend shapes."""
        pose_feature = (pose.local[:, 1:] - np.eye(3)).reshape(pose.local.shape[0], -1)[:, subset.pose_columns]
        rest = subset.rest[None] + np.einsum("tp,kcp->tkc", pose_feature, subset.posedirs)
        # Each joint's transform maps rest coordinates to world: x ↦ R_j (x − J_j) + p_j.
        rotations = pose.rotations[:, subset.joints]
        offsets = pose.positions[:, subset.joints] - np.einsum("tjab,jb->tja", rotations, self.joints[subset.joints])
        blended = np.einsum("km,tmab->tkab", subset.weights, rotations)
        return np.einsum("tkab,tkb->tka", blended, rest) + np.einsum("km,tma->tka", subset.weights, offsets)

    @property
    def rest_pelvis(self) -> np.ndarray:
        return self.joints[0]
