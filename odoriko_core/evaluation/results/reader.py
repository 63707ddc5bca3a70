"""What every section reads off a clip: joints on its own body, evaluator features, the shape metrics; and
the one way the protocol calls the generator."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from odoriko_core.body import Shape
from odoriko_core.evaluation.evaluators import EvaluatorSet, ShippedTextMotion, TextMotionEmbedder
from odoriko_core.evaluation.features import ReferenceSkeleton, evaluation_features
from odoriko_core.evaluation.results.heldout import Condition
from odoriko_core.evaluation.results.tables import Values
from odoriko_core.evaluation.shape import beta_bin_accuracy, beta_mae, beta_pve, gender_accuracy
from odoriko_core.motion import MotionClip, clip_joints
from odoriko_core.pipeline import Odoriko

SHAPE_ROWS = ("true shape", "canonical shape", "placeholder (no shape)")
SHAPE_COLUMNS = {"gender_acc": "Gender Acc", "bin_acc": "β-bin Acc", "beta_mae": "β MAE", "beta_pve_mm": "β PVE (mm)"}
"""The shape-awareness columns of Table 4, the keys `Reader.shape_metrics` returns."""


class Reader:
    """Everything the metrics read off one clip, computed once per clip."""

    def __init__(
        self,
        model: Odoriko,
        evaluators: EvaluatorSet,
        skeleton: ReferenceSkeleton,
        *,
        text_motion: TextMotionEmbedder | None = None,
    ) -> None:
        self.model, self.evaluators, self.skeleton = model, evaluators, skeleton
        self.text_motion = text_motion or ShippedTextMotion(evaluators, model.text_encoder, skeleton)

    def joints(self, clip: MotionClip) -> np.ndarray:
        return clip_joints(clip, self.model.body(clip.shape.gender)).numpy()[:, :22]

    def features(self, clips: Sequence[MotionClip]) -> list[np.ndarray]:
        return [evaluation_features(clip, self.skeleton) for clip in clips]

    def shape_metrics(self, features: list[np.ndarray], truth: Sequence[Shape]) -> Values:
        """Gender Acc, β-bin Acc, β MAE and β PVE (mm) of clips (their evaluator features) against the shapes
        they should show, read by the frozen evaluators."""
        true_betas = np.stack([s.betas_array() for s in truth])
        is_male = np.array([s.gender == "male" for s in truth])
        predicted = self.evaluators.predicted_betas(features)
        pve = [
            beta_pve(predicted[i : i + 1], true_betas[i : i + 1], self.model.body(shape.gender).data.shapedirs)
            for i, shape in enumerate(truth)
        ]
        return {
            "gender_acc": gender_accuracy(self.evaluators.male_probability(features), is_male),
            "bin_acc": beta_bin_accuracy(
                self.evaluators.predicted_bins(features), true_betas, bins=self.evaluators.bins
            ),
            "beta_mae": beta_mae(predicted, true_betas),
            "beta_pve_mm": 1000 * float(np.mean(pve)),
        }


def ablation_shapes(sample: Condition) -> list[Shape]:
    return [sample.clip.shape, Shape.canonical(), Shape("neutral")]
