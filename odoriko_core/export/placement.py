"""Where exported bodies go: the y-up frame that BVH and glTF tools expect, and side-by-side comparisons
(each body of a comparison in its own colour, the same in the GLB and the MP4).

The y-up export frame is SMPL's own rest frame (y up, the body facing +z, its left along +x), which is
also glTF's convention ("the front of an asset faces +Z"). World (X, Y, Z) maps to (−X, Z, Y): a body at
heading 0 (facing world +y) faces +z there, and the shaped rest pose needs no conversion at all: rest
offsets, rest vertices and the local joint rotations are the same numbers in both frames. Only the root
changes: its rotation becomes `WORLD_TO_Y_UP @ global_orient` and its position `WORLD_TO_Y_UP @ p`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from odoriko_core.body.shape import Shape
from odoriko_core.rotations import SMPL_REST_TO_WORLD

WORLD_TO_Y_UP = np.asarray(SMPL_REST_TO_WORLD, dtype=np.float64).T

DEFAULT_SPACING = 1.2  # metres between neighbouring bodies of a comparison
BODY_COLOURS: tuple[tuple[int, int, int], ...] = (
    (86, 148, 220),
    (231, 111, 81),
    (42, 157, 143),
    (233, 176, 64),
    (151, 117, 205),
    (214, 96, 150),
)
"""sRGB (0–255) colours of compared bodies, in turn: the studio's palette, so an export looks like its scene."""
Colour = tuple[int, int, int]


def body_colours(count: int, colours: Sequence[Colour] = ()) -> list[Colour]:
    """`colours` when given (one per body, as the studio passes them), else the palette in turn."""
    if colours:
        if len(colours) != count or any(len(c) != 3 or not all(0 <= v <= 255 for v in c) for c in colours):
            raise ValueError(f"need {count} sRGB colours of three 0–255 values, got {list(colours)}")
        return [tuple(int(v) for v in colour) for colour in colours]  # type: ignore[misc]
    return [BODY_COLOURS[index % len(BODY_COLOURS)] for index in range(count)]


def body_label(index: int, shape: Shape, *, names: Sequence[str] | None = None) -> str:
    """Two short lines over the `index`-th body, as the studio and the CLI's MP4s label it: "2 · female"
    and its largest βs ("size +2.0, weight −1.0", `names` for the βs)."""
    gender, _, betas = shape.summary(names=names).partition(" · ")
    return f"{index + 1} · {gender}\n{betas}"


def to_y_up(vectors: np.ndarray) -> np.ndarray:
    """(..., 3) world (z-up) points or directions -> the y-up export frame."""
    return np.asarray(vectors, dtype=np.float64) @ WORLD_TO_Y_UP.T


def side_by_side(count: int, *, spacing: float = DEFAULT_SPACING) -> np.ndarray:
    """(count, 3) world offsets that line bodies up left to right as a camera facing them sees them.

    Bodies at heading 0 face world +y, so a viewer facing them has world −x on their right; the row is
    centred on the origin, so a single body stays where its clip puts it.
    """
    if count < 1:
        raise ValueError(f"need at least one body, got {count}")
    if not np.isfinite(spacing) or spacing < 0:
        raise ValueError(f"spacing must be a non-negative number of metres, got {spacing}")
    offsets = np.zeros((count, 3))
    offsets[:, 0] = -(np.arange(count) - (count - 1) / 2) * spacing
    return offsets
