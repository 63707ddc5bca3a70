"""Scalar time curves the generators are built from: easing, ramps, periodic gait curves, envelopes."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.interpolate import PchipInterpolator


def smoothstep(x: np.ndarray) -> np.ndarray:
    """0 → 1 with zero slope at both ends (C¹), clamped outside [0, 1]."""
    x = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def ramp(t: np.ndarray, start: float, end: float) -> np.ndarray:
    """Smooth 0 → 1 between times `start` and `end` (any order-preserving units)."""
    if end <= start:
        return (np.asarray(t) >= start).astype(np.float64)
    return smoothstep((np.asarray(t, dtype=np.float64) - start) / (end - start))


def window(t: np.ndarray, rise: tuple[float, float], fall: tuple[float, float]) -> np.ndarray:
    """Smooth 0 → 1 over `rise`, 1 → 0 over `fall`: an envelope for an action inside a segment."""
    return ramp(t, *rise) * (1.0 - ramp(t, *fall))


def bump(t: np.ndarray, centre: float, half_width: float) -> np.ndarray:
    """Raised-cosine pulse: 1 at `centre`, 0 beyond ± `half_width`."""
    x = np.clip((np.asarray(t, dtype=np.float64) - centre) / half_width, -1.0, 1.0)
    return 0.5 * (1.0 + np.cos(np.pi * x))


class PeriodicCurve:
    """A smooth periodic curve through (phase, value) key points, phase in [0, 1): the shape of a gait angle.

    Monotone cubic (PCHIP) between keys, so a curve never overshoots its keys — a knee curve whose keys
    are all flexed never hyperextends.
    """

    def __init__(self, keys: Sequence[tuple[float, float]]) -> None:
        phases = np.asarray([p for p, _ in keys], dtype=np.float64)
        values = np.asarray([v for _, v in keys], dtype=np.float64)
        if phases[0] != 0.0 or np.any(np.diff(phases) <= 0) or phases[-1] >= 1.0:
            raise ValueError("key phases must start at 0, increase, and stay below 1")
        tiled = np.concatenate((phases - 1.0, phases, phases + 1.0, [2.0]))
        self._spline = PchipInterpolator(tiled, np.concatenate((values, values, values, values[:1])))
        self.mean = float(self._spline.integrate(0.0, 1.0))

    def __call__(self, phase: np.ndarray) -> np.ndarray:
        return self._spline(np.mod(phase, 1.0))

    def scaled(self, phase: np.ndarray, amplitude: float | np.ndarray, *, offset: float = 0.0) -> np.ndarray:
        """The curve with its excursion about the mean scaled by `amplitude`, then shifted by `offset`."""
        return self.mean + offset + amplitude * (self(phase) - self.mean)


def keyframes(t: np.ndarray, keys: Sequence[tuple[float, float]]) -> np.ndarray:
    """Ease-in-out through (time, value) keys with strictly increasing times; holds outside them."""
    times = np.asarray([k[0] for k in keys], dtype=np.float64)
    values = np.asarray([k[1] for k in keys], dtype=np.float64)
    if len(times) < 2 or np.any(np.diff(times) <= 0):
        raise ValueError("need two or more keys with increasing times")
    t = np.asarray(t, dtype=np.float64)
    index = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
    start, end = times[index], times[index + 1]
    return values[index] + (values[index + 1] - values[index]) * smoothstep((t - start) / (end - start))
