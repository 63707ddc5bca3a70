"""OdorikoModel: the generator (SAMT) and the estimation module of one checkpoint."""

from __future__ import annotations

from typing import Literal

from torch import nn

from odoriko_core.model.config import OdorikoConfig
from odoriko_core.model.estimator import EstimationModule
from odoriko_core.model.samt import ShapeAwareMotionTransformer

__all__ = ["OdorikoModel"]


class OdorikoModel(nn.Module):
    """``generator`` denoises 136-d motion (all generation tasks); ``estimator`` denoises the 142-d
    camera-aware motion from keypoints and estimates the body (video-to-motion)."""

    def __init__(self, config: OdorikoConfig) -> None:
        super().__init__()
        self.config = config
        self.generator = ShapeAwareMotionTransformer(config.generator)
        self.estimator = EstimationModule(config.estimator)

    def num_parameters(self, *, part: Literal["generator", "estimator"] | None = None) -> int:
        """Parameter count of the whole model, or of ``part`` ("generator" or "estimator")."""
        module = self if part is None else self.get_submodule(part)
        return sum(p.numel() for p in module.parameters())
