"""Odoriko's networks: the Shape-Aware Motion Transformer, the estimation module and their inputs."""

from odoriko_core.model.config import EstimatorConfig, OdorikoConfig, SAMTConfig
from odoriko_core.model.estimator import EstimationModule
from odoriko_core.model.inputs import ConditionBatch, Gender, ShapeBatch, ShapeMode
from odoriko_core.model.odoriko import OdorikoModel
from odoriko_core.model.outputs import DenoiserOutput
from odoriko_core.model.samt import ShapeAwareMotionTransformer

__all__ = [
    "ConditionBatch",
    "DenoiserOutput",
    "EstimationModule",
    "EstimatorConfig",
    "Gender",
    "OdorikoConfig",
    "OdorikoModel",
    "SAMTConfig",
    "ShapeAwareMotionTransformer",
    "ShapeBatch",
    "ShapeMode",
]
