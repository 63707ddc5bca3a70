"""Bringing source motion to the project's conventions: 20 fps and a z-up world.

Resampling evaluates the source at t0, t0 + 1/20, ...: rotations by slerp between the two neighbouring
source frames, translations and 2D points linearly. Where an output time falls on a source frame (60 → 20,
120 → 20) the source values are copied exactly, so integer-ratio resampling never changes a number.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

from odoriko_core.motion.clip import MOTION_FPS
from odoriko_core.rotations import (
    axis_angle_to_matrix,
    axis_angle_to_quaternion,
    matrix_to_axis_angle,
    matrix_to_quaternion,
    quaternion_to_axis_angle,
    quaternion_to_matrix,
)

# +90° about x: y → z, z → −y. Takes a y-up world (AIST++, FineDance, 3DPW, EMDB) to this project's
# z-up one, keeping it right-handed; the same rotation EDGE applies to AIST++.
Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])

# Output times closer than this (in source frames) to a source frame take that frame exactly.
_SNAP = 1e-6


@dataclass(frozen=True)
class TimeGrid:
    """Where each output frame falls between two source frames: lower + weight · (upper − lower)."""

    lower: np.ndarray  # (N,) int
    upper: np.ndarray  # (N,) int
    weight: np.ndarray  # (N,) in [0, 1); 0 means "exactly the lower frame"

    @classmethod
    def between(
        cls,
        *,
        num_frames: int,
        source_fps: float,
        start_s: float = 0.0,
        stop_s: float | None = None,
        target_fps: float = MOTION_FPS,
    ) -> TimeGrid:
        """Output times start_s + k / target_fps that are < stop_s (like a slice) and within the source."""
        if num_frames < 1 or not source_fps > 0:
            raise ValueError(f"need >= 1 source frame at a positive rate, got {num_frames} at {source_fps}")
        last_s = (num_frames - 1) / source_fps
        count = math.floor((last_s - start_s) * target_fps + _SNAP) + 1
        if stop_s is not None:
            count = min(count, math.ceil((stop_s - start_s) * target_fps - _SNAP))
        times = start_s + np.arange(max(count, 0)) / target_fps
        position = times * source_fps
        lower = np.clip(np.floor(position + _SNAP).astype(np.int64), 0, num_frames - 1)
        weight = np.clip(position - lower, 0.0, 1.0)
        weight[weight < _SNAP] = 0.0
        upper = np.minimum(lower + 1, num_frames - 1)
        return cls(lower=lower, upper=upper, weight=weight)

    def __len__(self) -> int:
        return int(self.lower.shape[0])

    def source_range(self) -> tuple[int, int]:
        """The source frames [first, stop) the output is made from."""
        return int(self.lower[0]), int(np.where(self.weight > 0, self.upper, self.lower)[-1]) + 1

    def _weight(self, ndim: int) -> np.ndarray:
        return self.weight.reshape(-1, *([1] * (ndim - 1)))

    def linear(self, values: np.ndarray) -> np.ndarray:
        """(T, ...) → (N, ...), linear between neighbours."""
        weight = self._weight(values.ndim)
        return values[self.lower] * (1.0 - weight) + values[self.upper] * weight

    def axis_angle(self, values: np.ndarray) -> np.ndarray:
        """(T, ..., 3) axis-angle → (N, ..., 3) by slerp."""
        blended = quaternion_to_axis_angle(self._slerp(values, axis_angle_to_quaternion)).numpy()
        return np.where(self._weight(values.ndim) == 0.0, values[self.lower], blended)

    def matrices(self, values: np.ndarray) -> np.ndarray:
        """(T, ..., 3, 3) rotation matrices → (N, ..., 3, 3) by slerp."""
        blended = quaternion_to_matrix(self._slerp(values, matrix_to_quaternion)).numpy()
        return np.where(self._weight(values.ndim) == 0.0, values[self.lower], blended)

    def keypoints(self, values: np.ndarray) -> np.ndarray:
        """(T, J, 3) points (x, y, confidence) → (N, J, 3): positions linear, confidence the lower of the two."""
        blended = self.linear(values)
        between = self.weight[:, None] > 0
        confidence = np.where(between, np.minimum(values[self.lower, :, 2], values[self.upper, :, 2]), blended[..., 2])
        return np.concatenate((blended[..., :2], confidence[..., None]), axis=-1)

    def _slerp(self, values: np.ndarray, to_quaternion: Callable[[torch.Tensor], torch.Tensor]) -> torch.Tensor:
        """Quaternion slerp between each output frame's two source frames (only those are converted)."""
        first = to_quaternion(torch.from_numpy(np.asarray(values[self.lower], dtype=np.float64)))
        second = to_quaternion(torch.from_numpy(np.asarray(values[self.upper], dtype=np.float64)))
        weight = torch.from_numpy(self._weight(first.ndim))
        dot = (first * second).sum(-1, keepdim=True)
        second = torch.where(dot < 0, -second, second)  # the shorter way round
        angle = torch.arccos(dot.abs().clamp(max=1.0))
        sin = torch.sin(angle)
        small = sin < 1e-6
        safe_sin = torch.where(small, torch.ones_like(sin), sin)
        first_weight = torch.where(small, 1.0 - weight, torch.sin((1.0 - weight) * angle) / safe_sin)
        second_weight = torch.where(small, weight, torch.sin(weight * angle) / safe_sin)
        return torch.nn.functional.normalize(first_weight * first + second_weight * second, dim=-1)


def y_up_to_z_up(global_orient: np.ndarray, transl: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotate a y-up SMPL motion into the z-up world: R → C·R, transl → C·transl.

    SMPL rotates the body about its rest pelvis J0(β), so this moves the pelvis to C·pelvis + (I − C)·J0(β):
    the right motion, offset by a constant (a few decimetres, mostly vertical). Grounding the clip with the
    body model removes the vertical part; the horizontal part is irrelevant once the clip is canonicalised.
    """
    rotation = torch.from_numpy(Y_UP_TO_Z_UP)
    root = rotation @ axis_angle_to_matrix(torch.from_numpy(np.asarray(global_orient, dtype=np.float64)))
    return matrix_to_axis_angle(root).numpy(), np.asarray(transl, dtype=np.float64) @ Y_UP_TO_Z_UP.T


def camera_rotation_to_z_up(world_to_camera: np.ndarray) -> np.ndarray:
    """A y-up world's world → camera rotations (..., 3, 3), re-expressed for the z-up world (R · Cᵀ)."""
    return np.asarray(world_to_camera, dtype=np.float64) @ Y_UP_TO_Z_UP.T


def mean_uprightness(global_orient: np.ndarray) -> float:
    """Mean z component of the body's rest up axis (SMPL +y) in the world: about 1 for a standing body."""
    root = axis_angle_to_matrix(torch.from_numpy(np.asarray(global_orient, dtype=np.float64)))
    return float(root[..., 2, 1].mean())
