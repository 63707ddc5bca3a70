"""The signed distance of the whole body: a smooth union of its parts, sampled on a grid."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from odoriko_core.body.build.constants import BLEND, TUBE_BLEND
from odoriko_core.body.build.primitives import Part, smooth_max


def part_distances(parts: Sequence[Part], points: np.ndarray, margin: float = 6 * BLEND) -> np.ndarray:
    """(N, P) signed distance of each point to each primitive; +inf where a point is far from its box."""
    out = np.full((len(points), len(parts)), np.inf)
    for index, part in enumerate(parts):
        lo, hi = part.shape.bounds()
        inside = np.all((points >= lo - margin) & (points <= hi + margin), axis=1)
        if np.any(inside):
            out[inside, index] = part.shape.sdf(points[inside])
    return out


class _Union:
    """Accumulates the body's smooth union: each limb's cones united tightly (`TUBE_BLEND`), the feet
    united and cut flat by the sole, then everything united softly (`BLEND`). Parts add their
    distances only where they were evaluated (near their box); elsewhere they count as far away."""

    def __init__(self, shape: tuple[int, ...]) -> None:
        self.body = np.zeros(shape)
        self.feet = np.zeros(shape)
        self.tubes: dict[str, np.ndarray] = {}

    def add(self, part: Part, where: object, d: np.ndarray) -> None:
        if part.tube:
            target = self.tubes.setdefault(part.tube, np.zeros_like(self.body))
            target[where] += np.exp(-np.minimum(d, 1.0) / TUBE_BLEND)
        else:
            target = self.feet if part.foot else self.body
            target[where] += np.exp(-np.minimum(d, 1.0) / BLEND)

    def distance(self, below_sole: np.ndarray) -> np.ndarray:
        """Signed distance, given how far below the sole plane each sample lies (sole - y)."""
        with np.errstate(divide="ignore"):
            body = self.body.copy()
            for total in self.tubes.values():
                body += total ** (TUBE_BLEND / BLEND)  # = exp(-d_tube / BLEND)
            cut = smooth_max(-BLEND * np.log(self.feet), below_sole, 0.5 * BLEND)
            body += np.exp(-cut / BLEND)
            return np.minimum(-BLEND * np.log(body), 6 * BLEND)


def body_sdf(parts: Sequence[Part], points: np.ndarray, sole: float) -> np.ndarray:
    """Signed distance of the body at points."""
    union = _Union((len(points),))
    for index, d in enumerate(part_distances(parts, points).T):
        near = np.isfinite(d)
        union.add(parts[index], near, d[near])
    return union.distance(sole - points[:, 1])


def grid_axes(parts: Sequence[Part], step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample positions: x mirrored about 0 with no sample on x = 0, y and z covering the body."""
    lo = np.min([p.shape.bounds()[0] for p in parts], axis=0) - 3 * step
    hi = np.max([p.shape.bounds()[1] for p in parts], axis=0) + 3 * step
    half = int(np.ceil(max(-lo[0], hi[0]) / step))
    xs = (np.arange(-half, half, dtype=np.float64) + 0.5) * step
    ys = lo[1] + step * np.arange(int(np.ceil((hi[1] - lo[1]) / step)) + 1)
    zs = lo[2] + step * np.arange(int(np.ceil((hi[2] - lo[2]) / step)) + 1)
    return xs, ys, zs


def grid_sdf(parts: Sequence[Part], sole: float, step: float) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
    """The body's signed distance on a grid, evaluated on the x > 0 half and mirrored bit-exactly.

    Each primitive is evaluated only inside its bounding box plus the blend margin.
    """
    xs, ys, zs = grid_axes(parts, step)
    positive = xs[len(xs) // 2 :]
    union = _Union((len(positive), len(ys), len(zs)))
    margin = 6 * BLEND
    for part in parts:
        lo, hi = part.shape.bounds()
        sx = slice(*np.searchsorted(positive, [lo[0] - margin, hi[0] + margin]))
        sy = slice(*np.searchsorted(ys, [lo[1] - margin, hi[1] + margin]))
        sz = slice(*np.searchsorted(zs, [lo[2] - margin, hi[2] + margin]))
        block = np.stack(np.meshgrid(positive[sx], ys[sy], zs[sz], indexing="ij"), axis=-1)
        if block.size:
            union.add(part, (sx, sy, sz), part.shape.sdf(block.reshape(-1, 3)).reshape(block.shape[:3]))
    half_values = union.distance(sole - ys[None, :, None] + np.zeros_like(union.body))
    return np.concatenate([half_values[::-1], half_values], axis=0), (xs, ys, zs)
