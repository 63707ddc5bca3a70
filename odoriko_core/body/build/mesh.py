"""The symmetric mesh: the decimated half mirrored, relaxed onto the surface, and its ownership."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.interpolate
import scipy.optimize
import scipy.sparse

from odoriko_core.body.build.constants import DEFORM_TEMPERATURE, EDGE_SCALE, GRID_STEP, MIRROR
from odoriko_core.body.build.decimate import decimate_half
from odoriko_core.body.build.dims import NEUTRAL_DIMS, Controls
from odoriko_core.body.build.joints import design_joints, sole_height
from odoriko_core.body.build.parts import body_parts
from odoriko_core.body.build.primitives import Part
from odoriko_core.body.build.sdf import body_sdf, grid_sdf, part_distances
from odoriko_core.body.build.surface import cut_left_half, extract_surface


@dataclass(frozen=True)
class SymmetricMesh:
    """A mesh laid out as [midline vertices (x = 0), left vertices (x > 0), their mirrors].

    Vertex `n_mid + i` (left) mirrors vertex `n_mid + n_side + i` (right); the layout makes every
    per-vertex quantity exactly symmetric by computing it on the left and copying it across.
    """

    verts: np.ndarray
    faces: np.ndarray
    n_mid: int
    n_side: int

    @property
    def half(self) -> slice:
        """Midline and left vertices: the ones computed; the right ones are their mirrors."""
        return slice(0, self.n_mid + self.n_side)

    def mirror_index(self) -> np.ndarray:
        """For every vertex, the index of its mirror image (midline vertices are their own)."""
        mid = np.arange(self.n_mid)
        left = self.n_mid + np.arange(self.n_side)
        return np.concatenate([mid, left + self.n_side, left])

    def complete(self, half_values: np.ndarray, flip: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
        """Full per-vertex array from its midline+left part; `flip` mirrors one value array."""
        return np.concatenate([half_values, flip(half_values[self.n_mid :])])


def mirror_points(p: np.ndarray) -> np.ndarray:
    """Reflect points through x = 0."""
    return p * MIRROR


def mirror_half_mesh(verts: np.ndarray, faces: np.ndarray, boundary: np.ndarray) -> SymmetricMesh:
    """Weld a half mesh to its reflection along the cut; right faces are wound the other way."""
    order = np.concatenate([np.flatnonzero(boundary), np.flatnonzero(~boundary)])
    n_mid, n_side = int(boundary.sum()), int((~boundary).sum())
    position = np.empty(len(verts), dtype=np.int64)
    position[order] = np.arange(len(verts))
    left_faces = position[faces]
    mirror = np.concatenate([np.arange(n_mid), np.arange(n_mid, n_mid + n_side) + n_side])
    right_faces = mirror[left_faces][:, ::-1]
    v = verts[order].copy()
    v[:n_mid, 0] = 0.0
    all_verts = np.concatenate([v, mirror_points(v[n_mid:])])
    return SymmetricMesh(all_verts, np.concatenate([left_faces, right_faces]), n_mid, n_side)


def symmetrize(mesh: SymmetricMesh, verts: np.ndarray) -> np.ndarray:
    """Copy the left half onto the right and put midline vertices back on x = 0."""
    half = verts[mesh.half].copy()
    half[: mesh.n_mid, 0] = 0.0
    return mesh.complete(half, mirror_points)


def vertex_normals(verts: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals (unit)."""
    tri = verts[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    out = np.zeros_like(verts)
    for k in range(3):
        np.add.at(out, faces[:, k], n)
    return out / np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-30)


def adjacency(faces: np.ndarray, n: int) -> scipy.sparse.csr_matrix:
    """Symmetric 0/1 vertex adjacency."""
    i = faces[:, [0, 1, 2, 1, 2, 0]].ravel()
    j = faces[:, [1, 2, 0, 0, 1, 2]].ravel()
    a = scipy.sparse.coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n)).tocsr()
    a.data[:] = 1.0
    return a


def project_to_surface(parts: Sequence[Part], sole: float, p: np.ndarray, steps: int = 1) -> np.ndarray:
    """Newton steps along the SDF gradient (forward differences) onto its zero level."""
    eps = 1e-5
    for _ in range(steps):
        d = body_sdf(parts, p, sole)
        grad = np.stack([body_sdf(parts, p + eps * axis, sole) - d for axis in np.eye(3)], axis=1) / eps
        p = p - (d / np.maximum(np.sum(grad**2, axis=1), 1e-12))[:, None] * grad
    return p


def relax(mesh: SymmetricMesh, parts: Sequence[Part], sole: float, iterations: int = 8) -> SymmetricMesh:
    """Tangential Laplacian smoothing, re-projected onto the surface: evens out triangle shapes."""
    a = adjacency(mesh.faces, len(mesh.verts))
    mean = scipy.sparse.diags(1.0 / np.asarray(a.sum(axis=1)).ravel()) @ a
    v = mesh.verts.copy()
    for iteration in range(iterations):
        n = vertex_normals(v, mesh.faces)
        step = mean @ v - v
        step -= np.sum(step * n, axis=1, keepdims=True) * n
        moved = v + 0.5 * step
        steps = 3 if iteration == iterations - 1 else 1
        half = project_to_surface(parts, sole, moved[mesh.half], steps=steps)
        v = symmetrize(mesh, mesh.complete(half, mirror_points))
    return dataclasses.replace(mesh, verts=v)


def neutral_mesh(step: float = GRID_STEP) -> SymmetricMesh:
    """The one topology shared by all genders: meshed from the neutral body's SDF."""
    dims, ctl = NEUTRAL_DIMS, Controls()
    parts = body_parts(dims, ctl)
    sole = sole_height(dims, ctl, design_joints(dims, ctl))
    values, axes = grid_sdf(parts, sole, step)
    verts, faces = extract_surface(values, axes)
    half_v, half_f, on_cut = cut_left_half(verts, faces)
    own = ownership(parts, half_v, DEFORM_TEMPERATURE)
    target = EDGE_SCALE * own @ np.array([p.edge for p in parts])
    half_v, half_f, on_cut = decimate_half(half_v, half_f, on_cut, target)
    return relax(mirror_half_mesh(half_v, half_f, on_cut), parts, sole)


def ownership(parts: Sequence[Part], points: np.ndarray, temperature: float) -> np.ndarray:
    """(N, P) soft assignment of points to primitives: softmax of -distance / temperature."""
    d = part_distances(parts, points)
    logits = -(d - np.min(d, axis=1, keepdims=True)) / temperature
    w = np.exp(logits)
    return w / np.sum(w, axis=1, keepdims=True)
