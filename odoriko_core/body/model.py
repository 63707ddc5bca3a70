"""`BodyModel`: one type for real SMPL files and the bundled body, both posed by smplx's LBS."""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from smplx.lbs import batch_rigid_transform, blend_shapes, lbs, vertices2joints

from odoriko_core.body.files import BodyModelData, read_body_model_file, resolve_body_file
from odoriko_core.body.shape import NUM_BETAS
from odoriko_core.rotations import axis_angle_to_matrix
from odoriko_core.skeleton import NUM_SMPL_JOINTS

_SUPPORT_DIRECTIONS = 100  # a Fibonacci sphere's: 20° apart
_EXACT_FRAMES = 8


@dataclass(frozen=True)
class BodyOutput:
    vertices: torch.Tensor  # (B, V, 3)
    joints: torch.Tensor  # (B, 24, 3)


HEIGHT_CHUNK = 256
"""Frames whose vertex heights are posed at once (`BodyModel.vertex_heights`)."""


@dataclass(frozen=True)
class _VertexRows:
    """Some vertices' rows of the model's arrays, gathered once, in float32: `lowest_height` poses the
    support vertices at every frame and every vertex at a few (gathering the pose blend shapes' columns
    at each call cost more than posing them)."""

    template: torch.Tensor  # (S, 3)
    shapedirs: torch.Tensor  # (S, 3, 10)
    posedirs: torch.Tensor  # (207, 3S)
    weights: torch.Tensor  # (S, 24)

    def heights(
        self, betas: torch.Tensor, pose_feature: torch.Tensor, transforms: torch.Tensor, z_offset: torch.Tensor
    ) -> torch.Tensor:
        """(B, S) posed heights: LBS's vertical row alone, for betas (1 or B, 10), pose features (B, 207),
        the joints' skinning transforms (B, 24, 4, 4) and the translations' heights (B,)."""
        shaped = self.template + blend_shapes(betas, self.shapedirs)
        posed = shaped + (pose_feature @ self.posedirs).reshape(len(pose_feature), -1, 3)
        vertical = self.weights @ transforms[:, :, 2, :]  # (B, S, 4)
        return (vertical[..., :3] * posed).sum(-1) + vertical[..., 3] + z_offset[:, None]


def _as_rotations(value: torch.Tensor | np.ndarray, *, name: str, batch: int | None) -> torch.Tensor:
    """Accept axis-angle (..., 3) or matrices (..., 3, 3); return (B, J, 3, 3)."""
    tensor = torch.as_tensor(value)
    if tensor.shape[-2:] == (3, 3):
        rotations = tensor.reshape(tensor.shape[0], -1, 3, 3) if tensor.ndim > 2 else tensor[None, None]
    elif tensor.shape[-1] == 3:
        rotations = axis_angle_to_matrix(tensor.reshape(tensor.shape[0], -1, 3))
    elif tensor.ndim == 2 and tensor.shape[-1] % 3 == 0:
        rotations = axis_angle_to_matrix(tensor.reshape(tensor.shape[0], -1, 3))
    else:
        raise ValueError(
            f"{name} must be axis-angle (B, J, 3) / (B, 3J) or matrices (B, J, 3, 3), got {tuple(tensor.shape)}"
        )
    if batch is not None and rotations.shape[0] != batch:
        raise ValueError(f"{name} has batch {rotations.shape[0]}, expected {batch}")
    if not torch.all(torch.isfinite(rotations)):
        raise ValueError(f"{name} contains NaN or infinity")
    return rotations


class BodyModel:
    """An SMPL-layout body of one gender; pose it with `forward` or, without skinning, `joints`.

    Poses take the 21 body joints of the motion representation or all 23 of SMPL; the hand joints
    default to the rest pose.
    """

    def __init__(self, data: BodyModelData, *, dtype: torch.dtype = torch.float64) -> None:
        self.data = data
        self.dtype = dtype
        self._v_template = torch.as_tensor(data.v_template, dtype=dtype)
        self._shapedirs = torch.as_tensor(data.shapedirs, dtype=dtype)
        self._posedirs = torch.as_tensor(data.posedirs.reshape(-1, data.posedirs.shape[-1]).T, dtype=dtype)
        self._j_regressor = torch.as_tensor(data.J_regressor, dtype=dtype)
        self._weights = torch.as_tensor(data.weights, dtype=dtype)
        self.parents = torch.as_tensor(data.parents, dtype=torch.long)

    @classmethod
    def load(
        cls, gender: str = "neutral", *, smpl_dir: Path | str | None = None, dtype: torch.dtype = torch.float64
    ) -> BodyModel:
        """The user's SMPL files when a folder is named (or $ODORIKO_SMPL_DIR is set), else the bundled body."""
        path = resolve_body_file(gender, smpl_dir=smpl_dir)
        return cls(_read_cached(path, gender), dtype=dtype)

    @property
    def gender(self) -> str:
        return self.data.gender

    @property
    def body_model_id(self) -> str:
        return self.data.body_model_id

    @property
    def faces(self) -> np.ndarray:
        return self.data.faces

    @property
    def num_vertices(self) -> int:
        return self.data.num_vertices

    @property
    def weights(self) -> torch.Tensor:
        return self._weights

    @property
    def landmark_vertex_ids(self) -> dict[str, int]:
        return self.data.landmark_vertex_ids

    def _betas(self, betas: torch.Tensor | np.ndarray | None, batch: int) -> torch.Tensor:
        if betas is None:
            return torch.zeros(batch, NUM_BETAS, dtype=self.dtype)
        tensor = torch.as_tensor(betas, dtype=self.dtype)
        if tensor.ndim == 1:
            tensor = tensor[None]
        if tensor.ndim != 2 or tensor.shape[1] != NUM_BETAS:
            raise ValueError(f"betas must be (B, {NUM_BETAS}), got {tuple(tensor.shape)}")
        if not torch.all(torch.isfinite(tensor)):
            raise ValueError("betas contain NaN or infinity")
        return tensor.expand(batch, -1) if tensor.shape[0] == 1 else tensor

    def shaped_vertices(self, betas: torch.Tensor | np.ndarray) -> torch.Tensor:
        """(B, V, 3) rest-pose vertices of the shaped body."""
        betas = self._betas(betas, 1 if np.ndim(betas) == 1 else len(betas))
        return self._v_template + blend_shapes(betas, self._shapedirs)

    def rest_joints(self, betas: torch.Tensor | np.ndarray) -> torch.Tensor:
        """(B, 24, 3) rest-pose joints: J_regressor applied to the shaped vertices, so bones follow β."""
        return vertices2joints(self._j_regressor, self.shaped_vertices(betas))

    def _posed_rest_joints(self, betas: torch.Tensor) -> torch.Tensor:
        """(B, 24, 3) rest joints of a batch of shapes, regressed once when every row is one shape (a
        clip's), not once per frame."""
        if bool(torch.all(betas == betas[:1])):
            return self.rest_joints(betas[:1]).expand(betas.shape[0], -1, -1)
        return self.rest_joints(betas)

    @functools.lru_cache(maxsize=8)  # noqa: B019 - a handful of vertex sets per body, kept for its lifetime
    def _rows_of(self, vertex_ids: bytes) -> _VertexRows:
        return self._rows(torch.as_tensor(np.frombuffer(vertex_ids, dtype=np.int64).copy()))

    def _full_pose(
        self, global_orient: torch.Tensor | np.ndarray, body_pose: torch.Tensor | np.ndarray
    ) -> torch.Tensor:
        root = _as_rotations(global_orient, name="global_orient", batch=None).to(self.dtype)
        if root.shape[1] != 1:
            raise ValueError(f"global_orient must hold one rotation per item, got {root.shape[1]}")
        body = _as_rotations(body_pose, name="body_pose", batch=root.shape[0]).to(self.dtype)
        if body.shape[1] not in (NUM_SMPL_JOINTS - 3, NUM_SMPL_JOINTS - 1):
            raise ValueError(f"body_pose must hold 21 or 23 joints, got {body.shape[1]}")
        hands = torch.eye(3, dtype=self.dtype).expand(root.shape[0], NUM_SMPL_JOINTS - 1 - body.shape[1], 3, 3)
        return torch.cat((root, body, hands), dim=1)

    def _translation(self, transl: torch.Tensor | np.ndarray | None, batch: int) -> torch.Tensor:
        if transl is None:
            return torch.zeros(batch, 3, dtype=self.dtype)
        tensor = torch.as_tensor(transl, dtype=self.dtype).reshape(-1, 3)
        if tensor.shape[0] != batch or not torch.all(torch.isfinite(tensor)):
            raise ValueError(
                f"transl must be finite with shape ({batch}, 3), got {tuple(torch.as_tensor(transl).shape)}"
            )
        return tensor

    def forward(
        self,
        *,
        global_orient: torch.Tensor | np.ndarray,
        body_pose: torch.Tensor | np.ndarray,
        betas: torch.Tensor | np.ndarray | None = None,
        transl: torch.Tensor | np.ndarray | None = None,
    ) -> BodyOutput:
        """Skinned vertices and joints of a batch of posed bodies."""
        pose = self._full_pose(global_orient, body_pose)
        batch = pose.shape[0]
        betas_tensor = self._betas(betas, batch)
        vertices, joints = lbs(
            betas_tensor,
            pose,
            self._v_template,
            self._shapedirs,
            self._posedirs,
            self._j_regressor,
            self.parents,
            self._weights,
            pose2rot=False,
        )
        offset = self._translation(transl, batch)[:, None]
        return BodyOutput(vertices=vertices + offset, joints=joints + offset)

    __call__ = forward

    def lowest_height(
        self,
        *,
        global_orient: torch.Tensor | np.ndarray,
        body_pose: torch.Tensor | np.ndarray,
        betas: torch.Tensor | np.ndarray | None = None,
        transl: torch.Tensor | np.ndarray | None = None,
    ) -> float:
        """The lowest vertex height over every frame of a posed sequence, without skinning every vertex
        of every frame as `forward` would (bench_grounding times the two).

        Every frame is first posed on the support vertices alone (`support_vertex_ids`: the few that are
        extreme in some direction for some body part), in float32, to rank the frames; then every vertex
        is posed at the `_EXACT_FRAMES` lowest-ranked frames, also in float32 (micrometres from float64),
        and of LBS only its vertical row. The answer is the full mesh's, unless the true lowest frame ranks
        below those on the support vertices, and even then it is off by no more than the support's error
        at that frame (tests/test_body_model.py bounds it).
        """
        pose = self._full_pose(global_orient, body_pose)
        batch = pose.shape[0]
        betas_tensor = self._betas(betas, batch)
        z_offset = self._translation(transl, batch)[:, 2].float()
        one_shape = bool(torch.all(betas_tensor == betas_tensor[:1]))  # a clip's: shape once, not per frame
        shape_rows = betas_tensor[:1] if one_shape else betas_tensor
        rest = self.rest_joints(shape_rows).expand(batch, -1, -1)
        pose_feature = (pose[:, 1:] - torch.eye(3, dtype=self.dtype)).reshape(batch, -1).float()
        _, transforms = batch_rigid_transform(pose, rest, self.parents, dtype=self.dtype)
        transforms = transforms.float()
        shape_rows = shape_rows.float()
        ranking = self._support_rows.heights(shape_rows, pose_feature, transforms, z_offset)
        frames = torch.argsort(ranking.min(dim=1).values)[:_EXACT_FRAMES]
        exact = self._all_rows.heights(
            shape_rows if one_shape else shape_rows[frames], pose_feature[frames], transforms[frames], z_offset[frames]
        )
        return float(exact.min())

    def vertex_heights(
        self,
        *,
        global_orient: torch.Tensor | np.ndarray,
        body_pose: torch.Tensor | np.ndarray,
        betas: torch.Tensor | np.ndarray | None = None,
        transl: torch.Tensor | np.ndarray | None = None,
        vertex_ids: np.ndarray,
    ) -> torch.Tensor:
        """(B, S) heights of the given vertices in every posed item, by LBS's vertical row alone in float32
        (micrometres from float64): what a foot's lowest point does frame by frame, without skinning the
        rest of the mesh."""
        pose = self._full_pose(global_orient, body_pose)
        batch = pose.shape[0]
        betas_tensor = self._betas(betas, batch)
        rest = self._posed_rest_joints(betas_tensor)
        pose_feature = (pose[:, 1:] - torch.eye(3, dtype=self.dtype)).reshape(batch, -1).float()
        _, transforms = batch_rigid_transform(pose, rest, self.parents, dtype=self.dtype)
        rows = self._rows_of(np.asarray(vertex_ids, dtype=np.int64).tobytes())
        z_offset = self._translation(transl, batch)[:, 2].float()
        betas_tensor, transforms = betas_tensor.float(), transforms.float()
        chunks = [  # a long clip in pieces: memory stays that of one piece whatever its length
            rows.heights(
                betas_tensor if len(betas_tensor) == 1 else betas_tensor[start : start + HEIGHT_CHUNK],
                pose_feature[start : start + HEIGHT_CHUNK],
                transforms[start : start + HEIGHT_CHUNK],
                z_offset[start : start + HEIGHT_CHUNK],
            )
            for start in range(0, batch, HEIGHT_CHUNK)
        ]
        return torch.cat(chunks) if chunks else torch.zeros(0, len(vertex_ids))

    def _rows(self, ids: torch.Tensor) -> _VertexRows:
        columns = (ids[:, None] * 3 + torch.arange(3)).reshape(-1)
        return _VertexRows(
            template=self._v_template[ids].float(),
            shapedirs=self._shapedirs[ids].float(),
            posedirs=self._posedirs[:, columns].float().contiguous(),
            weights=self._weights[ids].float(),
        )

    @functools.cached_property
    def _support_rows(self) -> _VertexRows:
        return self._rows(torch.as_tensor(self.support_vertex_ids))

    @functools.cached_property
    def _all_rows(self) -> _VertexRows:
        return self._rows(torch.arange(self.num_vertices))

    @functools.cached_property
    def support_vertex_ids(self) -> np.ndarray:
        """Vertices extreme along one of `_SUPPORT_DIRECTIONS` directions for one body part (the vertices a
        joint moves), in the rest pose: where a posed body's lowest point lies, bar a few millimetres."""
        count = _SUPPORT_DIRECTIONS
        index = np.arange(count) + 0.5
        polar, azimuth = np.arccos(1 - 2 * index / count), np.pi * (1 + 5**0.5) * index
        directions = np.stack([np.cos(azimuth) * np.sin(polar), np.sin(azimuth) * np.sin(polar), np.cos(polar)], axis=1)
        ids: set[int] = set()
        for joint in range(NUM_SMPL_JOINTS):
            part = np.flatnonzero(self.data.weights[:, joint] > 0.05)
            if part.size:
                ids.update(part[np.argmax(self.data.v_template[part] @ directions.T, axis=0)].tolist())
        return np.array(sorted(ids))

    def joints(
        self,
        *,
        global_orient: torch.Tensor | np.ndarray,
        body_pose: torch.Tensor | np.ndarray,
        betas: torch.Tensor | np.ndarray | None = None,
        transl: torch.Tensor | np.ndarray | None = None,
    ) -> torch.Tensor:
        """(B, 24, 3) posed joints by forward kinematics alone; the same result as `forward`, without skinning."""
        pose = self._full_pose(global_orient, body_pose)
        batch = pose.shape[0]
        rest = self._posed_rest_joints(self._betas(betas, batch))
        posed, _ = batch_rigid_transform(pose, rest, self.parents, dtype=self.dtype)
        return posed + self._translation(transl, batch)[:, None]


@functools.lru_cache(maxsize=16)
def _read_cached(path: Path, gender: str) -> BodyModelData:
    return read_body_model_file(path, gender=gender)
