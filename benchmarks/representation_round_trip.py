"""Measure encode → decode round-trip errors of the 136-d representation on the bundled body.

    python benchmarks/representation_round_trip.py

Random smooth 196-frame motions with more than a full turn (the test's generator), float64, both
genders; prints the largest errors in SMPL parameters and joints, raw and after canonicalisation.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from conftest import smooth_turning_clip  # noqa: E402

from odoriko_core.body import BodyModel, Shape  # noqa: E402
from odoriko_core.motion import canonicalize, clip_joints, decode, encode  # noqa: E402
from odoriko_core.rotations import axis_angle_to_matrix, matrix_to_axis_angle  # noqa: E402


def rotation_error(a: np.ndarray, b: np.ndarray) -> float:
    relative = axis_angle_to_matrix(torch.as_tensor(a)).transpose(-1, -2) @ axis_angle_to_matrix(torch.as_tensor(b))
    return float(matrix_to_axis_angle(relative).norm(dim=-1).max())


def main() -> None:
    rows = []
    for gender in ("female", "male"):
        body = BodyModel.load(gender)
        for seed in range(5):
            clip = smooth_turning_clip(
                seed=seed, shape=Shape(gender=gender, betas=np.random.default_rng(seed).normal(size=10))
            )
            features, start = encode(clip, body)
            back = decode(features, shape=clip.shape, body=body, start=start)
            canonical = canonicalize(clip, body)
            canonical_back = decode(encode(canonical, body)[0], shape=clip.shape, body=body)
            rows.append(
                (
                    rotation_error(back.global_orient, clip.global_orient),
                    rotation_error(back.body_pose, clip.body_pose),
                    float(np.abs(back.transl - clip.transl).max()),
                    float((clip_joints(back, body) - clip_joints(clip, body)).abs().max()),
                    float((clip_joints(canonical_back, body) - clip_joints(canonical, body)).abs().max()),
                )
            )
    worst = np.max(np.asarray(rows), axis=0)
    print("| quantity (max over 10 clips × 196 frames) | error |\n|---|---|")
    for name, value in zip(
        (
            "root orientation (rad)",
            "body joint rotations (rad)",
            "transl (m)",
            "joints (m)",
            "joints after canonicalisation (m)",
        ),
        worst,
        strict=True,
    ):
        print(f"| {name} | {value:.1e} |")


if __name__ == "__main__":
    main()
