"""Shared fixtures: a small body in SMPL's file layout, so body and motion tests need no bundled asset."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest
import torch

from odoriko_core.body import Shape
from odoriko_core.motion import MotionClip
from odoriko_core.rotations import SMPL_REST_TO_WORLD, axis_angle_to_matrix, matrix_to_axis_angle, rotation_about_z
from odoriko_core.skeleton import SMPL_PARENTS

# A rough SMPL-like T-pose skeleton (y up, facing +z, left = +x), metres.
TOY_JOINTS = np.array(
    [
        [0.0, 0.0, 0.0],
        [0.09, -0.08, 0.0],
        [-0.09, -0.08, 0.0],
        [0.0, 0.10, 0.0],
        [0.10, -0.48, 0.0],
        [-0.10, -0.48, 0.0],
        [0.0, 0.23, 0.0],
        [0.10, -0.88, -0.02],
        [-0.10, -0.88, -0.02],
        [0.0, 0.28, 0.0],
        [0.11, -0.94, 0.10],
        [-0.11, -0.94, 0.10],
        [0.0, 0.50, 0.0],
        [0.07, 0.40, 0.0],
        [-0.07, 0.40, 0.0],
        [0.0, 0.62, 0.02],
        [0.17, 0.42, 0.0],
        [-0.17, 0.42, 0.0],
        [0.43, 0.42, 0.0],
        [-0.43, 0.42, 0.0],
        [0.68, 0.42, 0.0],
        [-0.68, 0.42, 0.0],
        [0.76, 0.42, 0.0],
        [-0.76, 0.42, 0.0],
    ]
)
_TETRAHEDRON = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], dtype=np.float64) * 0.02
_TETRAHEDRON_FACES = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


def toy_body_arrays(seed: int = 0) -> dict[str, np.ndarray]:
    """Four vertices around each joint; each joint regresses to the centroid of its own four."""
    rng = np.random.default_rng(seed)
    vertices = (TOY_JOINTS[:, None, :] + _TETRAHEDRON[None]).reshape(-1, 3)
    num_vertices = vertices.shape[0]
    owner = np.repeat(np.arange(24), 4)
    regressor = np.zeros((24, num_vertices))
    regressor[owner, np.arange(num_vertices)] = 0.25
    weights = np.zeros((num_vertices, 24))
    weights[np.arange(num_vertices), owner] = 1.0
    # Smooth per-joint shape directions: each β moves a joint's four vertices together.
    shapedirs = np.repeat(rng.normal(scale=0.01, size=(24, 3, 10)), 4, axis=0)
    kintree = np.stack([np.array(SMPL_PARENTS, dtype=np.int64), np.arange(24)])
    kintree[0, 0] = 4294967295
    faces = (np.arange(24)[:, None, None] * 4 + _TETRAHEDRON_FACES[None]).reshape(-1, 3)
    return {
        "v_template": vertices,
        "shapedirs": shapedirs,
        "posedirs": np.zeros((num_vertices, 3, 207)),
        "J_regressor": regressor,
        "weights": weights,
        "kintree_table": kintree,
        "f": faces,
    }


@pytest.fixture()
def toy_smpl_dir(tmp_path: Path) -> Path:
    """A folder with SMPL_{FEMALE,MALE,NEUTRAL} files: .npz for two genders, a pickle for one."""
    folder = tmp_path / "smpl"
    folder.mkdir()
    for seed, gender in enumerate(("female", "male")):
        np.savez(folder / f"SMPL_{gender.upper()}.npz", **toy_body_arrays(seed))
    with (folder / "SMPL_NEUTRAL.pkl").open("wb") as handle:
        pickle.dump(toy_body_arrays(2), handle, protocol=2)
    return folder


def smooth_turning_clip(*, frames: int = 196, seed: int = 0, shape: Shape | None = None) -> MotionClip:
    """Random smooth motion: sums of sinusoids for every joint, a wandering path and more than a full turn."""
    rng = np.random.default_rng(seed)
    time = np.arange(frames)[:, None] / 20.0
    frequencies, phases = rng.uniform(0.2, 1.5, (3, 63)), rng.uniform(0, 2 * np.pi, (3, 63))
    amplitude = rng.uniform(0.05, 0.5, (3, 63))
    body_pose = (amplitude[:, None] * np.sin(2 * np.pi * frequencies[:, None] * time[None] + phases[:, None])).sum(0)
    yaw = torch.tensor(1.3 + 8.0 * np.sin(0.4 * time[:, 0]), dtype=torch.float64)  # turns both ways, > 2π range
    tilt = torch.tensor(0.2 * np.sin(2 * np.pi * 0.7 * time + rng.uniform(0, 6, 3)) * [1, 1, 0], dtype=torch.float64)
    root = rotation_about_z(yaw) @ axis_angle_to_matrix(tilt) @ torch.tensor(SMPL_REST_TO_WORLD, dtype=torch.float64)
    transl = np.stack(
        [
            np.cumsum(0.03 * np.cos(0.3 * time[:, 0])) + 0.7,
            np.cumsum(0.02 * np.sin(0.5 * time[:, 0])) - 1.2,
            0.9 + 0.05 * np.sin(3 * time[:, 0]),
        ],
        axis=-1,
    )
    return MotionClip(
        global_orient=matrix_to_axis_angle(root).numpy(),
        body_pose=body_pose.reshape(frames, 21, 3),
        transl=transl,
        shape=shape or Shape(gender="male", betas=rng.normal(size=10)),
    )


def noisy_clip(shape: Shape, frames: int = 12, *, metadata: dict[str, str] | None = None) -> MotionClip:
    """A clip of small random poses (seed 0): any body's motion, for files that store and restore one."""
    rng = np.random.default_rng(0)
    return MotionClip(
        global_orient=rng.normal(size=(frames, 3)) * 0.1,
        body_pose=rng.normal(size=(frames, 21, 3)) * 0.1,
        transl=rng.normal(size=(frames, 3)),
        shape=shape,
        metadata=metadata or {},
    )
