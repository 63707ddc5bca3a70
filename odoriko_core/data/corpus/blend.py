"""Blending rotation arrays: the slerp behind cross-fades and the stabilisation passes."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def _quaternions(matrices: np.ndarray) -> np.ndarray:
    return Rotation.from_matrix(matrices.reshape(-1, 3, 3)).as_quat().reshape(*matrices.shape[:-2], 4)


def slerp(a: np.ndarray, b: np.ndarray, weight: np.ndarray | float) -> np.ndarray:
    """Elementwise slerp between rotation-matrix arrays (..., 3, 3); `weight` broadcasts over the leading dims."""
    qa, qb = _quaternions(a), _quaternions(b)
    dot = np.sum(qa * qb, axis=-1, keepdims=True)
    qb = np.where(dot < 0, -qb, qb)  # the shorter way round
    dot = np.clip(np.abs(dot), 0.0, 1.0)
    w = np.broadcast_to(np.asarray(weight, dtype=np.float64), qa.shape[:-1])[..., None]
    angle = np.arccos(dot)
    sin = np.sin(angle)
    near = sin < 1e-6
    safe = np.where(near, 1.0, sin)
    wa = np.where(near, 1.0 - w, np.sin((1.0 - w) * angle) / safe)
    wb = np.where(near, w, np.sin(w * angle) / safe)
    q = wa * qa + wb * qb
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return Rotation.from_quat(q.reshape(-1, 4)).as_matrix().reshape(a.shape)


def yaw_of(matrices: np.ndarray, *, forward_rest: tuple[float, float, float] = (0.0, 0.0, 1.0)) -> np.ndarray:
    """World yaw of a rest-frame forward axis under world rotations (..., 3, 3); 0 = facing +y."""
    forward = matrices @ np.asarray(forward_rest)
    return np.arctan2(-forward[..., 0], forward[..., 1])
