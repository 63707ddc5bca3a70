"""Numbers beside the bodies: what each body's motion measures, by the evaluation module's own functions.

The studio exists to show that bodies move differently under one condition; this table says by how
much. Every figure comes from `odoriko_core.evaluation` (the same gait, hip-excursion and beat measures
the results tables use, a walk's hips on its treadmill frame), read off the body's joints; none is
re-implemented here.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, fields

import numpy as np

from odoriko_core.body import BodyModel, Shape
from odoriko_core.motion import MotionClip, clip_joints
from odoriko_core.motion.beats import beat_hit_rate, kinematic_beats
from odoriko_core.motion.biomechanics import gait_parameters, hip_excursion, jump_height
from odoriko_core.motion.physical import physical_measures
from studio.server.markup import literal

__all__ = ["PLOTTED", "BodyMeasures", "measure", "measures_csv", "measures_table"]


@dataclass(frozen=True)
class BodyMeasures:
    """One body's figures; None where a measure does not apply (no steady gait, no music)."""

    height_m: float
    stride_m: float | None
    cadence_spm: float | None
    speed_ms: float | None
    hip_ellipse_m: float
    hip_axis_m: float
    com_sway_m: float
    jump_m: float
    beat_hits: float | None
    float_cm: float
    """Median height of the lower foot while a foot bears weight (`motion.physical`)."""
    skate: float
    """Share of flat-foot frames in which the foot slides faster than 2.5 cm/frame; NaN with no flat foot."""


def measure(clip: MotionClip, body: BodyModel, *, music_beats: Sequence[int] | None = None) -> BodyMeasures:
    all_joints = clip_joints(clip, body).numpy()
    joints = all_joints[:, :22]
    rest = body.shaped_vertices(clip.shape.betas_array())[0, :, 1]  # SMPL's rest pose stands along +y
    try:
        gait = gait_parameters(joints, fps=clip.fps)
        stride, cadence, speed = gait.stride_length, gait.cadence, gait.speed
    except ValueError:  # fewer than two plants of each foot: no steady gait to measure
        stride = cadence = speed = None
    hips = hip_excursion(joints, walking=stride is not None)
    hits = None
    if music_beats is not None and len(music_beats):
        beats = np.asarray(music_beats)
        hits = beat_hit_rate(kinematic_beats(joints), beats[beats < clip.num_frames])
    physical = physical_measures(clip, body, joints=all_joints)
    return BodyMeasures(
        height_m=float(rest.max() - rest.min()),
        stride_m=stride,
        cadence_spm=cadence,
        speed_ms=speed,
        hip_ellipse_m=hips["HEA"],
        hip_axis_m=hips["HSA"],
        com_sway_m=hips["MCD"],
        jump_m=jump_height(joints),
        beat_hits=hits,
        float_cm=physical.float_cm,
        skate=physical.skate,
    )


PLOTTED: dict[str, tuple[str, float]] = {
    "stride (m)": ("stride_m", 1.0),
    "cadence (steps/min)": ("cadence_spm", 1.0),
    "speed (m/s)": ("speed_ms", 1.0),
    "HEA (cm)": ("hip_ellipse_m", 100.0),
    "HSA (cm)": ("hip_axis_m", 100.0),
    "MCD (cm)": ("com_sway_m", 100.0),
    "jump (cm)": ("jump_m", 100.0),
    "height (m)": ("height_m", 1.0),
    "beat hits": ("beat_hits", 1.0),
    "float (cm)": ("float_cm", 1.0),
    "skate (%)": ("skate", 100.0),
}
"""The measures a sweep can plot against its β, by label: the field and its display scale."""


def plotted(measures: BodyMeasures, label: str) -> float:
    """One measure for the sweep plot, NaN where it does not apply (a gap in the line)."""
    name, scale = PLOTTED[label]
    value = getattr(measures, name)
    return float("nan") if value is None else value * scale


def _cell(value: float | None, scale: float = 1.0, digits: int = 2) -> str:
    return "–" if value is None else f"{value * scale:.{digits}f}"


def measures_table(rows: Sequence[tuple[str, BodyMeasures]]) -> str:
    """Two markdown tables, one row per body (its title shown as text): the gait and the jump, then the hips
    and the feet, so that neither is wider than the panel."""
    dance = any(measures.beat_hits is not None for _, measures in rows)

    def table(header: tuple[str, ...], cells_of: Callable[[BodyMeasures], list[str]]) -> list[str]:
        # Figures right-aligned, each after an en space: viser's tables have no cell padding, and two
        # neighbouring figures ran together ("0.1412.5").
        lines = ["| body | " + " | ".join(header) + " |", "|---" + "|---:" * len(header) + "|"]
        return lines + [
            "| " + " | ".join([literal(title), *(f"&ensp;{cell}" for cell in cells_of(m))]) + " |" for title, m in rows
        ]

    gait = table(
        ("height m", "stride m", "steps/min", "m/s", "jump cm", *(("beat hits",) if dance else ())),
        lambda m: [
            _cell(m.height_m),
            _cell(m.stride_m),
            _cell(m.cadence_spm, digits=0),
            _cell(m.speed_ms),
            _cell(m.jump_m, 100, 1),
            *([_cell(m.beat_hits)] if dance else []),
        ],
    )
    hips_and_feet = table(
        ("HEA cm", "HSA cm", "MCD cm", "float cm", "skate %"),
        lambda m: [
            _cell(m.hip_ellipse_m, 100, 1),
            _cell(m.hip_axis_m, 100, 1),
            _cell(m.com_sway_m, 100, 1),
            _cell(m.float_cm, 1, 1),
            _cell(None if np.isnan(m.skate) else m.skate, 100, 0),
        ],
    )
    return "\n".join(gait) + "\n\n" + "\n".join(hips_and_feet)


def measures_csv(rows: Sequence[tuple[str, Shape, BodyMeasures]], *, beta_names: Sequence[str]) -> bytes:
    """The table for a spreadsheet, a sweep's data with it: one row per body, its gender and β, and every
    figure in SI units under its field's name (skate a share, float in cm as the table has it), empty
    where a measure does not apply."""
    names = [field.name for field in fields(BodyMeasures)]
    betas = [f"beta{index}_{name}" for index, name in enumerate(beta_names)]
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(["body", "gender", *betas, *names])
    for title, shape, measures in rows:
        values = [asdict(measures)[name] for name in names]
        writer.writerow(
            [
                title,
                shape.gender,
                *(f"{beta:g}" for beta in shape.betas[: len(betas)]),
                *("" if v is None or np.isnan(v) else f"{v:.6g}" for v in values),
            ]
        )
    return text.getvalue().encode("utf-8")
