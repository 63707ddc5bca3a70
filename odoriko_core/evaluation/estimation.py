"""Video-to-motion (pose estimation) errors: MPJPE, PA-MPJPE, PVE and acceleration error.

The paper (appendix B) evaluates EMDB and 3DPW on SMPL's 24 joints "in a root-relative coordinate
system by subtracting the global root translation": every frame of the prediction and of the ground
truth is centred on its own root (SMPL's pelvis, joint 0) before MPJPE, PVE and the acceleration
error. WHAM's and TRAM's evaluation code, whose tables the paper compares with, centres on the
midpoint of the hips instead: pass `root=(1, 2)` for that. Odoriko's 22 joints are completed to 24
by zero hand rotations before forward kinematics (appendix B), which leaves every joint position as
it was: the hand joints sit where the wrists' rotations put them.

Points are (T, N, 3), joints or vertices, in metres, and so are the results; the papers report
millimetres (× 1000). The acceleration error is in metres per frame² (VIBE, WHAM and TRAM report it
× 1000 under the label mm/s², still per frame²).
"""

from __future__ import annotations

import numpy as np

Root = int | tuple[int, ...] | None
"""Joints whose mean each frame is centred on; None compares the points as given."""

PELVIS = 0


def _pair(pred: np.ndarray, target: np.ndarray, name: str, *, min_frames: int = 1) -> tuple[np.ndarray, np.ndarray]:
    pred, target = np.asarray(pred, dtype=np.float64), np.asarray(target, dtype=np.float64)
    if pred.shape != target.shape or pred.ndim != 3 or pred.shape[0] < min_frames or pred.shape[2] != 3:
        raise ValueError(
            f"predicted and target {name} must both be (T >= {min_frames}, N, 3), got {pred.shape} and {target.shape}"
        )
    return pred, target


def _root_position(joints: np.ndarray, root: Root) -> np.ndarray:
    """(T, 1, 3) mean of the `root` joints each frame (zeros when root is None)."""
    if root is None:
        return np.zeros((len(joints), 1, 3))
    indices = np.atleast_1d(root)
    if indices.size == 0 or indices.min() < -joints.shape[1] or indices.max() >= joints.shape[1]:
        raise ValueError(f"root {root} is not a joint of {joints.shape[1]}")
    return joints[:, indices].mean(axis=1, keepdims=True)


def _mean_distance(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b, axis=-1).mean())


def mpjpe(pred: np.ndarray, target: np.ndarray, *, root: Root = PELVIS) -> float:
    """MPJPE: the mean over frames and joints of the Euclidean joint error, each frame of either
    sequence (T, J, 3) first centred on its own root (the paper's root-relative protocol)."""
    pred, target = _pair(pred, target, "joints")
    return _mean_distance(pred - _root_position(pred, root), target - _root_position(target, root))


def similarity_align(pred: np.ndarray, target: np.ndarray) -> np.ndarray:
    """`pred` (T, N, 3) moved, frame by frame, by the rotation, uniform scale and translation that best
    fit it to `target` in least squares: Umeyama 1991's closed form, the `compute_similarity_transform`
    of HMR, VIBE and WHAM. The SVD's last axis is flipped when needed, so the fit is never a reflection."""
    pred, target = _pair(pred, target, "points")
    pred_mean, target_mean = pred.mean(axis=1, keepdims=True), target.mean(axis=1, keepdims=True)
    x, y = pred - pred_mean, target - target_mean
    u, singular, vt = np.linalg.svd(np.einsum("tni,tnj->tij", x, y))  # x^T y = U S V^T
    sign = np.sign(np.linalg.det(np.einsum("tij,tjk->tik", u, vt)))
    flip = np.ones((len(pred), 3))
    flip[:, 2] = np.where(sign == 0, 1.0, sign)
    rotation = np.einsum("tji,tj,tkj->tik", vt, flip, u)  # V diag(flip) U^T: rotates x onto y
    scale = (singular * flip).sum(axis=1) / (x**2).sum(axis=(1, 2))
    return scale[:, None, None] * np.einsum("tij,tnj->tni", rotation, x) + target_mean


def pa_mpjpe(pred: np.ndarray, target: np.ndarray) -> float:
    """PA-MPJPE: MPJPE after `similarity_align` fits each predicted frame (T, J, 3) to its target;
    the fit's translation makes any root centring irrelevant."""
    pred, target = _pair(pred, target, "joints")
    return _mean_distance(similarity_align(pred, target), target)


def pve(
    pred_vertices: np.ndarray,
    target_vertices: np.ndarray,
    *,
    pred_joints: np.ndarray | None = None,
    target_joints: np.ndarray | None = None,
    root: Root = PELVIS,
) -> float:
    """PVE: the mean over frames and vertices of the Euclidean vertex error (T, V, 3). With the joints
    (T, J, 3) of both meshes given, each mesh is centred on its own root joint first, as in MPJPE
    (WHAM's `batch_align_by_pelvis` moves the vertices with the joints); without, as given."""
    pred_vertices, target_vertices = _pair(pred_vertices, target_vertices, "vertices")
    if (pred_joints is None) != (target_joints is None):
        raise ValueError("give both pred_joints and target_joints, or neither")
    if pred_joints is not None and target_joints is not None:
        pred_joints, target_joints = _pair(pred_joints, target_joints, "joints")
        if len(pred_joints) != len(pred_vertices):
            raise ValueError(f"joints have {len(pred_joints)} frames, vertices {len(pred_vertices)}")
        pred_vertices = pred_vertices - _root_position(pred_joints, root)
        target_vertices = target_vertices - _root_position(target_joints, root)
    return _mean_distance(pred_vertices, target_vertices)


def acceleration_error(pred: np.ndarray, target: np.ndarray, *, root: Root = PELVIS) -> float:
    """Acceleration error (Kanazawa et al. 2019, HMMR; VIBE's `compute_error_accel`): the mean over
    frames 1..T−2 and joints of |a_pred − a_target|, a = x[t+1] − 2x[t] + x[t−1], on the root-centred
    joints (T, J, 3) as WHAM and TRAM compute it; metres per frame²."""
    pred, target = _pair(pred, target, "joints", min_frames=3)
    pred, target = pred - _root_position(pred, root), target - _root_position(target, root)
    return _mean_distance(np.diff(pred, n=2, axis=0), np.diff(target, n=2, axis=0))
