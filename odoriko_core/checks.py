"""Argument checks shared by every boundary (the API, the CLI, project files, the studio).

A Python user passes numpy scalars as readily as Python ones (`seed=np.int64(3)`, `guidance=np.float32(2.5)`),
so both are accepted and returned as plain Python values, which torch and JSON take. A bool is an int to
Python but never a count or a number here (`steps=True` is a mistake, not one step), and a number must be
finite and inside its range, so that it fails at the boundary with its name and not deep in torch.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["MAX_SEED", "check_flag", "check_integer", "check_number", "check_seed"]

MAX_SEED = 2**63 - 1
"""The largest seed torch's generator takes; a negative one it would read as another seed."""


def check_integer(name: str, value: object, low: int, high: int) -> int:
    """`value` as an int, if it is a (numpy) integer, not a bool, in [low, high]."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer) or not low <= value <= high:
        raise ValueError(f"{name} must be an integer in [{low}, {high}], got {value!r}")
    return int(value)


def check_number(name: str, value: object, low: float, high: float) -> float:
    """`value` as a float, if it is a real (numpy) number, not a bool, finite and in [low, high]."""
    real = isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool | np.bool_)
    if not real or not math.isfinite(value) or not low <= value <= high:  # type: ignore[arg-type]
        raise ValueError(f"{name} must be a number in [{low:g}, {high:g}], got {value!r}")
    return float(value)  # type: ignore[arg-type]


def check_flag(name: str, value: object) -> bool:
    """`value` if it is True or False (numpy's too); 1, "yes" or None are not flags."""
    if not isinstance(value, bool | np.bool_):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def check_seed(name: str, value: object) -> int:
    return check_integer(name, value, 0, MAX_SEED)
