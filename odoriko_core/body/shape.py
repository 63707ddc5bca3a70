"""`Shape`: the subject a motion belongs to (SMPL gender and ten β), validated once at the boundary."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

GENDERS: tuple[str, ...] = ("female", "male", "neutral")
NUM_BETAS = 10


# β are standard deviations of the body model's shape space: real bodies lie within about ±3, and past
# ±10 the mesh is no body at all (β = 1e9 would move vertices by 10^7 m).
MAX_ABS_BETA = 10.0


def _as_betas(values: object) -> tuple[float, ...]:
    try:
        array = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"betas must be {NUM_BETAS} numbers, got {values!r}") from error
    if array.shape != (NUM_BETAS,):
        raise ValueError(f"betas must have shape ({NUM_BETAS},), got shape {array.shape}")
    if not np.all(np.isfinite(array)) or np.abs(array).max() > MAX_ABS_BETA:
        raise ValueError(f"betas must be finite and within ±{MAX_ABS_BETA:g}, got {array.tolist()}")
    return tuple(float(value) for value in array)


@dataclass(frozen=True)
class Shape:
    """SMPL gender and shape coefficients.

    β only means something relative to one body model: the bundled body's directions are not SMPL's.
    """

    gender: str = "neutral"
    betas: tuple[float, ...] = field(default=(0.0,) * NUM_BETAS)

    def __post_init__(self) -> None:
        if not isinstance(self.gender, str) or self.gender.lower() not in GENDERS:
            raise ValueError(f"gender must be one of {GENDERS}, got {self.gender!r}")
        object.__setattr__(self, "gender", self.gender.lower())
        object.__setattr__(self, "betas", _as_betas(self.betas))

    @classmethod
    def canonical(cls) -> Shape:
        """The paper's canonical-shape baseline: male, β = 0."""
        return cls(gender="male")

    def with_beta(self, index: int, value: float) -> Shape:
        if not 0 <= index < NUM_BETAS:
            raise ValueError(f"beta index must be in [0, {NUM_BETAS}), got {index}")
        betas = list(self.betas)
        betas[index] = value
        return Shape(gender=self.gender, betas=tuple(betas))

    def betas_array(self) -> np.ndarray:
        return np.asarray(self.betas, dtype=np.float64)

    def summary(self, *, names: Iterable[str] | None = None, top: int = 2) -> str:
        """A short label such as "female · height +2.0, weight −1.0" (the largest |β| first)."""
        labels = list(names) if names is not None else [f"β{index}" for index in range(NUM_BETAS)]
        order = sorted(range(NUM_BETAS), key=lambda index: -abs(self.betas[index]))
        parts = [f"{labels[i]} {self.betas[i]:+.1f}" for i in order[:top] if not math.isclose(self.betas[i], 0.0)]
        return f"{self.gender} · " + (", ".join(parts) if parts else "β = 0")
