"""The joint regressor (non-negative vertex averages that land on the designed joints) and landmarks."""

from __future__ import annotations

import numpy as np
import scipy.interpolate
import scipy.optimize
import scipy.sparse

from odoriko_core.body.build.constants import LABEL_TEMPERATURE, LANDMARK_NAMES, NUM_BETAS, NUM_JOINTS
from odoriko_core.body.build.dims import NEUTRAL_DIMS, Controls, Dims, controls_for
from odoriko_core.body.build.joints import design_joints
from odoriko_core.body.build.mesh import SymmetricMesh, ownership
from odoriko_core.body.build.parts import body_parts
from odoriko_core.body.build.skinning import SWAP
from odoriko_core.skeleton import SMPL_JOINT_NAMES, SMPL_PARENTS

SPINE_RINGS = (0, 3, 6, 9)  # joints inside the trunk: regressed from a horizontal ring of vertices


def regressor_row(
    points: np.ndarray, joint: np.ndarray, dirs: np.ndarray, joint_dirs: np.ndarray
) -> tuple[np.ndarray, float]:
    """Non-negative weights summing to 1 that average `points` onto `joint`, closest to uniform.

    The same weights should also move the joint as the design does for each β (`dirs` are the
    points' per-unit-β displacements (k, 3, 10), `joint_dirs` the joint's (3, 10)); that is asked in
    the least-squares sense. Solved as a non-negative least-squares with the equalities weighted
    heavily, then polished onto the template equalities exactly on the active set. Returns the
    weights and the remaining template error (m).
    """
    k = len(points)
    exact = np.vstack([np.ones(k), points.T])
    target = np.concatenate([[1.0], joint])
    follow = dirs.transpose(1, 2, 0).reshape(-1, k)
    system = np.vstack([1e3 * exact, 3e2 * follow, np.eye(k)])
    rhs = np.concatenate([1e3 * target, 3e2 * joint_dirs.reshape(-1), np.full(k, 1.0 / k)])
    w = scipy.optimize.nnls(system, rhs, maxiter=50 * k)[0]
    for _ in range(8):
        active = w > 1e-12
        sub = exact[:, active]
        w[active] += sub.T @ np.linalg.lstsq(sub @ sub.T, target - exact @ w, rcond=None)[0]
        w = np.maximum(w, 0.0)
    return w, float(np.linalg.norm(exact @ w - target))


def joint_candidates(j: int, verts: np.ndarray, owner: np.ndarray, at: np.ndarray, grow: float) -> np.ndarray:
    """Vertices around joint j (designed at `at`) whose dominant bone (`owner`) meets there.

    Trunk joints take a horizontal ring of the trunk; the others the nearest such vertices, out to
    `grow` times the nearest distance (grown by the caller until the joint lies in their hull).
    """
    children = [c for c, parent in enumerate(SMPL_PARENTS) if parent == j]
    allowed = {j, *children} | ({SMPL_PARENTS[j]} if SMPL_PARENTS[j] >= 0 else set())
    ok = np.isin(owner, sorted(allowed))
    if at[0] > 1e-9:
        ok &= verts[:, 0] > 0.0
    elif at[0] < -1e-9:
        ok &= verts[:, 0] < 0.0
    if j in SPINE_RINGS:
        ok &= np.abs(verts[:, 0]) < 0.22
        return np.flatnonzero(ok & (np.abs(verts[:, 1] - at[1]) < 0.012 * grow))
    d = np.linalg.norm(verts - at, axis=1)
    return np.flatnonzero(ok & (d < grow * float(np.min(d[ok])) + 0.005))


def joint_regressor(
    verts: np.ndarray, dirs: np.ndarray, weights: np.ndarray, joints: np.ndarray, joint_dirs: np.ndarray
) -> np.ndarray:
    """(24, V) rows of non-negative vertex weights that reproduce the designed joints on `verts` and
    follow them under each β."""
    dominant = np.argmax(weights, axis=1)
    out = np.zeros((NUM_JOINTS, len(verts)))
    for j in range(NUM_JOINTS):
        for grow in (1.3, 1.6, 2.0, 2.5, 3.0, 4.0):
            ids = joint_candidates(j, verts, dominant, joints[j], grow)
            if len(ids) < 8:
                continue
            w, error = regressor_row(verts[ids], joints[j], dirs[ids], joint_dirs[j])
            if error < 1e-9:
                break
        else:
            raise RuntimeError(f"cannot regress joint {SMPL_JOINT_NAMES[j]} from its vertices")
        out[j, ids] = w / w.sum()
    return out


def joint_directions(dims: Dims) -> np.ndarray:
    """(24, 3, 10) designed joint motion per unit β (central differences, like the shapedirs)."""
    out = np.zeros((NUM_JOINTS, 3, NUM_BETAS))
    for k in range(NUM_BETAS):
        unit = np.zeros(NUM_BETAS)
        unit[k] = 1.0
        plus, minus = design_joints(dims, controls_for(unit)), design_joints(dims, controls_for(-unit))
        out[:, :, k] = 0.5 * (plus - minus)
    return out


def symmetric_regressor(mesh: SymmetricMesh, regressor: np.ndarray) -> np.ndarray:
    """Make the regressor exactly mirror-symmetric: right rows mirror left rows, midline rows average."""
    mirror = mesh.mirror_index()
    mirrored = regressor[SWAP][:, mirror]
    return 0.5 * (regressor + mirrored)


def landmark_ids(mesh: SymmetricMesh, verts: np.ndarray) -> np.ndarray:
    """Vertex ids of smplx's extra keypoints (face, feet, finger tips) on the neutral template."""
    parts = body_parts(NEUTRAL_DIMS, Controls())
    j = design_joints(NEUTRAL_DIMS, Controls())
    own = ownership(parts, verts, LABEL_TEMPERATURE)
    names = [p.name for p in parts]
    left = verts[:, 0] > 0.0

    def owned(*part_names: str) -> np.ndarray:
        return own[:, [names.index(n) for n in part_names]].sum(axis=1) > 0.5

    def best(mask: np.ndarray, score: np.ndarray) -> int:
        return int(np.flatnonzero(mask)[np.argmax(score[mask])])

    x, y, z = verts.T
    head = owned("cranium", "jaw", "chin", "nose")
    ids = {"nose": best(head & (np.abs(x) < 1e-9), z)}
    eye_y = j[15, 1] + 0.090
    ids["leye"] = best(head & left & (np.abs(y - eye_y) < 0.012), z - 2.0 * np.abs(x - 0.032))
    ids["lear"] = best(owned("ear") & left, x)
    toes, foot = owned("toes") & left, owned("toes", "midfoot", "heel") & left
    ids["LBigToe"] = best(toes, z - 0.5 * (x - j[10, 0]))
    ids["LSmallToe"] = best(toes, z + 0.5 * (x - j[10, 0]))
    ids["LHeel"] = best(foot & (y < j[7, 1] - 0.04), -z - 0.3 * y)
    thumb = owned("thumb") & left
    thumb_part = parts[names.index("thumb")].shape
    direction = (thumb_part.b - thumb_part.a) / np.linalg.norm(thumb_part.b - thumb_part.a)
    ids["lthumb"] = best(thumb, verts @ direction)
    fingers = owned("fingers") & left
    width = NEUTRAL_DIMS.hand_half_width
    for name, across in (("lindex", 0.6), ("lmiddle", 0.2), ("lring", -0.2), ("lpinky", -0.6)):
        column = fingers & (np.abs(z - j[22, 2] - across * width) < 0.2 * width)
        ids[name] = best(column, x - 2.0 * np.abs(y - j[22, 1]))
    mirror = mesh.mirror_index()
    right = {
        "reye": "leye",
        "rear": "lear",
        "RBigToe": "LBigToe",
        "RSmallToe": "LSmallToe",
        "RHeel": "LHeel",
        "rthumb": "lthumb",
        "rindex": "lindex",
        "rmiddle": "lmiddle",
        "rring": "lring",
        "rpinky": "lpinky",
    }
    for r, source in right.items():
        ids[r] = int(mirror[ids[source]])
    return np.array([ids[name] for name in LANDMARK_NAMES], dtype=np.int64)
