"""Estimation from keypoints: MPJPE, PA-MPJPE, PVE and acceleration error of the estimated motion posed on
the true shape, a neutral body, zero β and the estimated shape (the paper's shape ablation)."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from odoriko_core.body import Shape
from odoriko_core.evaluation import estimation
from odoriko_core.evaluation.results.heldout import HeldOut, ResultsConfig
from odoriko_core.evaluation.results.reader import Reader
from odoriko_core.evaluation.results.tables import interval, markdown_table
from odoriko_core.motion import clip_joints, clip_vertices


def _padded_24(joints: torch.Tensor) -> np.ndarray:
    """Appendix B's 24-joint protocol: joints relative to the pelvis, and the two hands, which neither side
    has, at zero in that root-relative frame (zeroed in the world frame they would carry the root's path)."""
    relative = (joints - joints[:, :1]).numpy()
    relative[:, 22:] = 0.0
    return relative


def estimation_table(reader: Reader, held: HeldOut, config: ResultsConfig) -> tuple[list[str], dict[str, Any]]:
    model = reader.model
    rows = ("true shape", "neutral body", "zero β (estimated gender)", "estimated shape")
    values: dict[str, dict[str, list[float]]] = {
        row: {"mpjpe": [], "pa_mpjpe": [], "pve": [], "accel": []} for row in rows
    }
    correct, beta_errors = [], []
    for sample in held.estimations:
        result = model.estimate(keypoints=sample.keypoints_2d, steps=config.steps, seed=sample.index, raw=config.raw)
        truth = sample.clip
        frames = min(truth.num_frames, result.clip.num_frames)
        truth = truth.slice(0, frames)
        target_body = model.body(truth.shape.gender)
        target_world = clip_joints(truth, target_body)
        target_joints = _padded_24(target_world)
        target_vertices = clip_vertices(truth, target_body).numpy()
        correct.append(result.shape.gender == truth.shape.gender)
        beta_errors.append(float(np.abs(result.shape.betas_array() - truth.shape.betas_array()).mean()))
        shapes = (truth.shape, Shape("neutral"), Shape(result.shape.gender), result.shape)
        for row, shape in zip(rows, shapes, strict=True):
            clip = result.clip.slice(0, frames).with_shape(shape)
            body = model.body(shape.gender)
            world = clip_joints(clip, body)
            joints = _padded_24(world)
            vertices = clip_vertices(clip, body).numpy()
            values[row]["mpjpe"].append(1000 * estimation.mpjpe(joints, target_joints))
            values[row]["pa_mpjpe"].append(1000 * estimation.pa_mpjpe(joints, target_joints))
            values[row]["pve"].append(
                1000
                * estimation.pve(
                    vertices, target_vertices, pred_joints=world.numpy(), target_joints=target_world.numpy()
                )
            )
            values[row]["accel"].append(1000 * estimation.acceleration_error(joints, target_joints))
    table = {
        row: {name: interval([float(np.mean(v))]) for name, v in metrics.items()} for row, metrics in values.items()
    }
    columns = {"mpjpe": "MPJPE (mm)", "pa_mpjpe": "PA-MPJPE (mm)", "pve": "PVE (mm)", "accel": "Accel (mm/frame²)"}
    lines = [
        f"{len(held.estimations)} held-out clips, keypoints projected through the corpus's random cameras with "
        "detector noise; the estimated motion posed on each body. 24-joint protocol (appendix B): joints "
        "relative to the pelvis, the two hand joints zero on both sides; PVE relative to the same root. "
        f"Estimated gender correct for {np.mean(correct):.3f} of the clips; β MAE {np.mean(beta_errors):.3f}.",
        "",
        *markdown_table("body used", table, columns),
    ]
    summary = {"rows": table, "gender_accuracy": float(np.mean(correct)), "beta_mae": float(np.mean(beta_errors))}
    return lines, summary
