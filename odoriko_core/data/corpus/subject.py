"""`Subject`: one sampled body — its shape, rig, measurements and the motion style its shape implies."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from odoriko_core.body import BodyModel, Shape
from odoriko_core.data.corpus.anthropometry import Anthropometry, measure
from odoriko_core.data.corpus.poses import Angles, standing_pose
from odoriko_core.data.corpus.rig import REST_TO_WORLD, Rig
from odoriko_core.data.corpus.rules import BodyStyle, body_style

GENDERS = ("female", "male")
BETA_RANGE = 2.5


@dataclass(frozen=True)
class Standing:
    """The standing pose placed on the floor (heading 0, pelvis above the origin)."""

    local: np.ndarray  # (22, 3, 3), root = world orientation
    rotations: np.ndarray  # (24, 3, 3) world joint rotations
    pelvis: np.ndarray  # (3,)
    ankles: np.ndarray  # (2, 3) left, right
    toes: np.ndarray  # (2, 3) left, right toe-base joints: the balls of the feet


@dataclass(frozen=True)
class Subject:
    shape: Shape
    rig: Rig
    anthropometry: Anthropometry
    style: BodyStyle

    @functools.cached_property
    def standing(self) -> Standing:
        local = Angles(standing_pose(self.style)[None]).rotations()
        local[:, 0] = REST_TO_WORLD @ local[:, 0]
        relative = self.rig.forward(local, np.zeros((1, 3)))
        height = -self.rig.skin(relative, self.rig.sole)[0, :, 2].min()
        pelvis = np.array([0.0, 0.0, height])
        positions = relative.positions[0] + pelvis
        return Standing(
            local=local[0],
            rotations=relative.rotations[0],
            pelvis=pelvis,
            ankles=positions[[7, 8]],
            toes=positions[[10, 11]],
        )


@functools.lru_cache(maxsize=4)
def _body(gender: str) -> BodyModel:
    return BodyModel.load(gender)


def make_subject(shape: Shape, *, body: BodyModel | None = None) -> Subject:
    """The subject of a shape, on the bundled body unless another body model is given."""
    body = body or _body(shape.gender)
    rig = Rig(body, shape)
    anthropometry = measure(rig)
    reference = measure(Rig(body, Shape(gender=shape.gender)))
    style = body_style(anthropometry, gender=shape.gender, reference=reference)
    return Subject(shape=shape, rig=rig, anthropometry=anthropometry, style=style)


def sample_shape(rng: np.random.Generator) -> Shape:
    """Gender uniform over female/male; each β from a normal with σ = 1 truncated to ±2.5 (by rejection),
    so most bodies are ordinary and the extremes still appear."""
    gender = GENDERS[int(rng.integers(2))]
    betas = rng.normal(size=10)
    while np.any(np.abs(betas) > BETA_RANGE):
        outside = np.abs(betas) > BETA_RANGE
        betas[outside] = rng.normal(size=int(outside.sum()))
    return Shape(gender=gender, betas=tuple(float(b) for b in betas))
