"""Names from what a body's motion was made from and its shape, for files, zip members and glTF nodes."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from odoriko_core.body.shape import Shape
from odoriko_core.io import safe_filename
from odoriko_core.motion.clip import MotionClip

__all__ = ["made_from_stem", "shape_name"]


def shape_name(shape: Shape, *, names: Sequence[str] | None = None) -> str:
    """A name part that tells bodies apart: "female_beta0_2.0_beta1_-1.0", gender and the two largest
    βs (`Shape.summary`; `names` for the βs, as the studio labels them: "male_size_2.0")."""
    summary = shape.summary(names=names).replace("β = 0", "beta 0").replace("β", "beta").replace("−", "-")
    return safe_filename(summary.replace("·", " "))


def made_from_stem(clips: Sequence[MotionClip]) -> str:
    """A file name from the first clip's condition: its prompt, else the song it dances to ("dance to
    happy_electronic_1"), else the upload it was estimated from; "" when it records none."""
    metadata = clips[0].metadata
    song = Path(metadata.get("music", "")).stem
    source = Path(metadata.get("estimated_from", "")).stem
    made_from = (
        metadata.get("prompt", "")
        or (f"dance to {song}" if song else "")
        or (f"estimated from {source}" if source else "")
    )
    return safe_filename(made_from) if made_from else ""
