"""Build the bundled procedural body: three SMPL-layout files (male, female, neutral) from a script.

SMPL's licence forbids redistributing its files, so the project ships its own body in exactly SMPL's
layout and the same smplx LBS code path poses both. Everything here is deterministic (no randomness):
rebuilding gives byte-identical files with the same libraries and CPU kernels (numpy's SIMD targets,
the BLAS kernel: `writer.build_environment`), and elsewhere the same numbers up to their rounding.

Pipeline, one module each (this file is the recipe that runs them):

1. *Design*: a table of body dimensions per gender (`Dims`) plus ten shape controls, one per β
   (`Controls`), give the 24 joints and a list of SDF primitives (tapered capsules, ellipsoids, rounded
   boxes and one lofted torso).
2. *Mesh*: the neutral body's smooth-union signed distance is sampled on a grid and meshed with marching
   cubes; the left half is cut off at x = 0, decimated to a size field, mirrored and relaxed onto the
   surface. The mesh is exactly left/right symmetric and is the one topology of all three genders.
3. *Deform*: each vertex keeps its local coordinates in every primitive (axial position, offset in
   units of the radius); re-evaluating the primitives for other dimensions moves it. Gender templates
   are this map to the male/female dimensions; each β direction is its central difference per unit.
4. *Rig*: skinning weights from per-primitive bone rules, smoothed and pruned; a J_regressor solved so
   the joints are non-negative vertex averages that land on the designed joints.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from odoriko_core.body.build.constants import (
    BODY_MODEL_ID,
    GENDER_FILES,
    LANDMARK_NAMES,
    NUM_JOINTS,
    NUM_POSE_BASIS,
    ROOT_PARENT,
)
from odoriko_core.body.build.deform import Embedding, deform, embed_mesh, shape_directions
from odoriko_core.body.build.dims import BETA_NAMES, GENDER_DIMS, NEUTRAL_DIMS, Controls, controls_for
from odoriko_core.body.build.joints import design_joints
from odoriko_core.body.build.mesh import SymmetricMesh, neutral_mesh
from odoriko_core.body.build.regressor import joint_directions, joint_regressor, landmark_ids, symmetric_regressor
from odoriko_core.body.build.skinning import skinning_weights
from odoriko_core.body.build.writer import write_environment, write_npz
from odoriko_core.skeleton import SMPL_PARENTS

__all__ = [
    "BETA_NAMES",
    "BODY_MODEL_ID",
    "GENDER_DIMS",
    "GENDER_FILES",
    "LANDMARK_NAMES",
    "Controls",
    "Rig",
    "build_body_files",
    "build_rig",
    "controls_for",
    "design_joints",
    "gender_arrays",
    "main",
    "write_npz",
]


@dataclass(frozen=True)
class Rig:
    """What all three genders share: topology, embedding, skinning weights and landmarks."""

    mesh: SymmetricMesh
    embedding: Embedding
    weights: np.ndarray
    landmarks: np.ndarray


def build_rig() -> Rig:
    """Mesh the neutral body once and rig it; the genders are then deformations of it."""
    mesh = neutral_mesh()
    emb = embed_mesh(mesh)
    neutral = deform(mesh, emb, NEUTRAL_DIMS, Controls())
    return Rig(mesh, emb, skinning_weights(mesh), landmark_ids(mesh, neutral))


def gender_arrays(rig: Rig, gender: str) -> dict[str, np.ndarray]:
    """The arrays of one SMPL-layout file, keyed as SMPL's files are (plus the body's extras)."""
    dims = GENDER_DIMS[gender]
    verts = deform(rig.mesh, rig.embedding, dims, Controls())
    dirs = shape_directions(rig.mesh, rig.embedding, dims)
    joints = design_joints(dims, Controls())
    regressor = joint_regressor(verts, dirs, rig.weights, joints, joint_directions(dims))
    regressor = symmetric_regressor(rig.mesh, regressor)
    kintree = np.stack([np.array(SMPL_PARENTS, dtype=np.int64), np.arange(NUM_JOINTS, dtype=np.int64)])
    kintree[0, 0] = ROOT_PARENT
    return {
        "v_template": verts,
        "shapedirs": dirs.astype(np.float32),
        "posedirs": np.zeros((len(verts), 3, NUM_POSE_BASIS), dtype=np.float32),
        "J_regressor": regressor,
        "weights": rig.weights,
        "kintree_table": kintree,
        "f": rig.mesh.faces.astype(np.int64),
        "landmark_names": np.array(LANDMARK_NAMES),
        "landmark_vertex_ids": rig.landmarks,
        "beta_names": np.array(BETA_NAMES),
        "body_model_id": np.array(BODY_MODEL_ID),
        "gender": np.array(gender),
    }


def build_body_files(out_dir: Path) -> list[Path]:
    """Build the three bundled body files into `out_dir`; returns their paths (female, male, neutral)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rig = build_rig()
    paths = []
    for gender in ("female", "male", "neutral"):
        path = out_dir / GENDER_FILES[gender]
        write_npz(path, gender_arrays(rig, gender))
        paths.append(path)
    write_environment(out_dir)
    return paths


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Build the bundled procedural body files (deterministic).")
    parser.add_argument("--out", default=str(Path(__file__).resolve().parents[3] / "assets" / "body"))
    args = parser.parse_args(argv)
    for path in build_body_files(Path(args.out)):
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
