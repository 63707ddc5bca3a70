"""Marching cubes on the sampled distance, and the left half of that surface."""

from __future__ import annotations

import numpy as np
from skimage.measure import marching_cubes


def extract_surface(values: np.ndarray, axes: tuple[np.ndarray, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Marching cubes of the zero level in world coordinates, faces wound outward."""
    step = float(axes[1][1] - axes[1][0])
    verts, faces, _, _ = marching_cubes(values, 0.0, spacing=(step, step, step), method="lewiner")
    verts = verts.astype(np.float64) + np.array([axes[0][0], axes[1][0], axes[2][0]])
    faces = faces.astype(np.int64)
    return verts, faces if signed_volume(verts, faces) > 0 else faces[:, ::-1]


def signed_volume(verts: np.ndarray, faces: np.ndarray) -> float:
    """Enclosed volume, positive when the faces are wound outward."""
    tri = verts[faces]
    return float(np.sum(np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2]))) / 6.0)


def cut_left_half(verts: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The x >= 0 half of a closed mesh whose vertices all avoid x = 0; returns (verts, faces, on_cut)."""
    left = verts[:, 0] > 0.0
    inside = left[faces]
    kept = [faces[inside.all(axis=1)]]
    cut_index: dict[tuple[int, int], int] = {}
    new_points: list[np.ndarray] = []

    def cut(a: int, b: int) -> int:
        key = (min(a, b), max(a, b))
        if key not in cut_index:
            t = verts[a, 0] / (verts[a, 0] - verts[b, 0])
            point = verts[a] + t * (verts[b] - verts[a])
            point[0] = 0.0
            cut_index[key] = len(verts) + len(new_points)
            new_points.append(point)
        return cut_index[key]

    extra = []
    crossing = inside.any(axis=1) & ~inside.all(axis=1)
    for face, flags in zip(faces[crossing], inside[crossing], strict=True):
        if flags.sum() == 1:  # one vertex inside: keep the corner triangle (in, cut, cut)
            f = np.roll(face, -int(np.argmax(flags)))
            extra.append((f[0], cut(f[0], f[1]), cut(f[2], f[0])))
        else:  # two inside: keep the quad, split in two
            f = np.roll(face, -(int(np.argmin(flags)) + 1))
            c1, c2 = cut(f[1], f[2]), cut(f[2], f[0])
            extra += [(f[0], f[1], c1), (f[0], c1, c2)]
    all_verts = np.concatenate([verts, np.array(new_points).reshape(-1, 3)])
    all_faces = np.concatenate(kept + [np.array(extra, dtype=np.int64).reshape(-1, 3)])
    used = np.unique(all_faces)
    remap = np.full(len(all_verts), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    on_cut = used >= len(verts)
    return all_verts[used], remap[all_faces], on_cut


Vec = tuple[float, float, float]
