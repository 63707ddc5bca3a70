"""Deformation: the neutral mesh carried to other dimensions and controls (genders and β directions)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from odoriko_core.body.build.constants import DEFORM_TEMPERATURE, NUM_BETAS
from odoriko_core.body.build.dims import NEUTRAL_DIMS, Controls, Dims, controls_for
from odoriko_core.body.build.joints import design_joints
from odoriko_core.body.build.mesh import SymmetricMesh, mirror_points, ownership, symmetrize, vertex_normals
from odoriko_core.body.build.parts import body_parts
from odoriko_core.body.build.primitives import Part, ramp


@dataclass(frozen=True)
class Embedding:
    """Where each computed (midline + left) vertex sits in the neutral primitives that carry it."""

    rest_parts: tuple[Part, ...]
    carriers: tuple[tuple[int, np.ndarray, np.ndarray, np.ndarray], ...]  # (part, vertex ids, local, share)
    breast_profile: np.ndarray


def breast_profile(points: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """Bump height (0..1) of the breasts on the neutral chest: compact, rounded, fuller below centre."""
    out = np.zeros(len(points))
    cy = joints[9, 1] + 0.008
    for side in (1.0, -1.0):
        dx = (points[:, 0] - side * 0.086) / 0.076
        dy = points[:, 1] - cy
        dy = np.where(dy > 0, dy / 0.092, dy / 0.062)
        out += np.maximum(1.0 - dx**2 - dy**2, 0.0) ** 2
    return out * ramp(points[:, 2], 0.02, 0.07)


def embed_mesh(mesh: SymmetricMesh) -> Embedding:
    """Local coordinates of every computed vertex in each primitive with a noticeable share of it."""
    parts = tuple(body_parts(NEUTRAL_DIMS, Controls()))
    points = mesh.verts[mesh.half]
    share = ownership(parts, points, DEFORM_TEMPERATURE)
    share[share < 1e-9] = 0.0
    share /= share.sum(axis=1, keepdims=True)
    carriers = []
    for index, part in enumerate(parts):
        ids = np.flatnonzero(share[:, index] > 0.0)
        if len(ids):
            carriers.append((index, ids, part.shape.local(points[ids]), share[ids, index]))
    joints = design_joints(NEUTRAL_DIMS, Controls())
    return Embedding(parts, tuple(carriers), breast_profile(points, joints))


def deform(mesh: SymmetricMesh, emb: Embedding, dims: Dims, ctl: Controls) -> np.ndarray:
    """The neutral mesh carried to a body's dimensions and controls (exactly symmetric)."""
    parts = body_parts(dims, ctl)
    half = np.zeros((mesh.n_mid + mesh.n_side, 3))
    for index, ids, local, share in emb.carriers:
        half[ids] += share[:, None] * parts[index].shape.embed(local, emb.rest_parts[index].shape)
    verts = symmetrize(mesh, mesh.complete(half, mirror_points))
    if dims.breast > 0.0:  # pushed out along the normal turned forward and a little down
        push = vertex_normals(verts, mesh.faces)[mesh.half] + (0.0, -0.15, 0.7)
        push /= np.linalg.norm(push, axis=1, keepdims=True)
        half = verts[mesh.half] + (dims.breast * ctl.size * emb.breast_profile)[:, None] * push
        verts = symmetrize(mesh, mesh.complete(half, mirror_points))
    return verts


def shape_directions(mesh: SymmetricMesh, emb: Embedding, dims: Dims) -> np.ndarray:
    """(V, 3, 10) per-unit β displacements: central differences at β = 0 of this body."""
    out = np.zeros((len(mesh.verts), 3, NUM_BETAS))
    for k in range(NUM_BETAS):
        unit = np.zeros(NUM_BETAS)
        unit[k] = 1.0
        plus = deform(mesh, emb, dims, controls_for(unit))
        minus = deform(mesh, emb, dims, controls_for(-unit))
        out[:, :, k] = 0.5 * (plus - minus)
    return out
