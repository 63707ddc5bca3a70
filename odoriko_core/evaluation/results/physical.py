"""The physical table as a results section: how the real and every generated row meet the floor.

`summarise` and `summary_table` are also what `benchmarks/physical_table.py` prints, so the figures of
docs/results.md's before/after table and `evaluate`'s section are read by one piece of code.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from odoriko_core.body import BodyModel
from odoriko_core.diffusion.windows import window_seams
from odoriko_core.evaluation.heldout import generate_for
from odoriko_core.evaluation.results.heldout import HeldOut, ResultsConfig
from odoriko_core.evaluation.results.reader import SHAPE_ROWS
from odoriko_core.motion import MOTION_FPS, MotionClip, clip_joints
from odoriko_core.motion.physical import (
    HOVER_HEIGHT,
    SKATE_SPEED,
    PhysicalMeasures,
    off_seam_pops,
    physical_measures,
    seam_pop,
)
from odoriko_core.pipeline import Odoriko

PHYSICAL_TITLE = "Physical (feet on the floor)"
FLOAT_LIMIT_CM = 0.5
"""Issue 39's targets: a clip floats when its median weight-bearing foot is higher than this, and goes
through the floor when any vertex is lower than −this."""
SEAM_POP_LIMIT = 2.0
"""Issue 39's target: the largest acceleration at a seam at most this many times the clip's median."""
SKATE_MARGIN = 3.0
"""Issue 39's target: walks, jogs and runs skate at most this many points more than the real clips."""
PEAK_RATIO = 1.5
"""Issue 39's target: the peak joint speed at most this many times the real clips'."""
SEAM_FRAMES = 280
"""14 s walks: two windows, one seam (`window_seams`)."""
COLUMNS = {
    "clips": "clips",
    "float_cm": "float (cm)",
    "floating": f"clips > {FLOAT_LIMIT_CM:g} cm (%)",
    "hover": "hover (%)",
    "skate": "skate (%)",
    "lowest_cm": "lowest (cm)",
    "under_floor": f"clips < −{FLOAT_LIMIT_CM:g} cm (%)",
    "peak_ms": "peak speed (m/s)",
    "jitter_cm": "jitter (cm/f³)",
}
"""The summary's keys and their column headers: medians over clips, except the shares of clips (float,
under the floor) and the lowest vertex of all (the minimum)."""
LEGEND = (
    f"float: the median height of the lower foot's lowest vertex over the frames a foot bears weight (issue 39's "
    f"target ≤ {FLOAT_LIMIT_CM:g} cm), then the share of clips above {FLOAT_LIMIT_CM:g} cm; hover: the share of "
    f"those frames more than {100 * HOVER_HEIGHT:g} cm up; skate: the share of flat-foot frames sliding faster "
    f"than {100 * SKATE_SPEED:g} cm/frame; lowest: the lowest vertex of any clip, then the share of clips with a "
    f"vertex under −{FLOAT_LIMIT_CM:g} cm; peak speed: the 99th percentile over frames of the fastest joint; "
    "jitter: the joints' mean third difference. Medians over clips; docs/metrics.md defines each."
)


def summarise(measures: Sequence[PhysicalMeasures]) -> dict[str, float]:
    """The row of a set of clips (`COLUMNS`' keys): shares and percentages in %, lengths in cm."""

    def median(name: str, scale: float = 1.0) -> float:
        values = [getattr(m, name) for m in measures]
        return scale * float(np.nanmedian(values)) if np.isfinite(values).any() else float("nan")

    return {
        "clips": float(len(measures)),
        "float_cm": median("float_cm"),
        "floating": 100 * float(np.mean([m.float_cm > FLOAT_LIMIT_CM for m in measures])),
        "hover": median("hover", 100),
        "skate": median("skate", 100),
        "lowest_cm": float(min(m.penetration_cm for m in measures)),
        "under_floor": 100 * float(np.mean([m.penetration_cm < -FLOAT_LIMIT_CM for m in measures])),
        "peak_ms": median("peak_joint_speed_ms"),
        "jitter_cm": median("jitter_cm"),
    }


def _cell(name: str, value: float) -> str:
    if not np.isfinite(value):
        return "—"
    digits = {"clips": 0, "floating": 0, "hover": 0, "skate": 0, "under_floor": 0, "jitter_cm": 3}.get(name, 2)
    return f"{value:.{digits}f}"


def summary_table(title: str, rows: Mapping[str, Mapping[str, float]]) -> list[str]:
    """A markdown table of `summarise` rows."""
    lines = [f"| {title} | " + " | ".join(COLUMNS.values()) + " |", "|---|" + "---:|" * len(COLUMNS)]
    for label, row in rows.items():
        lines.append(f"| {label} | " + " | ".join(_cell(name, row[name]) for name in COLUMNS) + " |")
    return lines


def _measured(model: Odoriko, clips: Sequence[MotionClip]) -> list[PhysicalMeasures]:
    return [physical_measures(clip, model.body(clip.shape.gender)) for clip in clips]


def _per_family(
    held: HeldOut, real: Sequence[PhysicalMeasures], generated: Sequence[PhysicalMeasures]
) -> dict[str, dict[str, dict[str, float]]]:
    """The single-action captions' rows by family, real beside the true-shape generation."""
    families: dict[str, tuple[list[PhysicalMeasures], list[PhysicalMeasures]]] = {}
    for sample, r, g in zip(held.text_a, real, generated, strict=True):
        if sample.families is not None and len(sample.families) == 1:
            pair = families.setdefault(sample.families[0], ([], []))
            pair[0].append(r)
            pair[1].append(g)
    return {family: {"real": summarise(r), "generated": summarise(g)} for family, (r, g) in sorted(families.items())}


def _family_lines(families: Mapping[str, Mapping[str, Mapping[str, float]]]) -> list[str]:
    names = ("float_cm", "skate", "peak_ms")
    lines = [
        "Single-action captions by family, real (R) beside the true-shape row (G); the targets: walks, jogs and "
        f"runs skate at most {SKATE_MARGIN:g} points more than the real clips, and no family's peak speed is over "
        f"{PEAK_RATIO:g} × theirs.",
        "",
        "| family | clips | float R | float G | skate R | skate G | peak R | peak G (× R) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for family, rows in families.items():
        real, generated = rows["real"], rows["generated"]
        cells = [f"{_cell(n, real[n])} | {_cell(n, generated[n])}" for n in names]
        ratio = generated["peak_ms"] / real["peak_ms"] if real["peak_ms"] > 0 else float("nan")
        cells[-1] += f" ({ratio:.2f})" if np.isfinite(ratio) else ""
        lines.append(f"| {family} | {real['clips']:.0f} | " + " | ".join(cells) + " |")
    return lines


def within_seam_limit(pops: Sequence[float]) -> int:
    """How many seam pops meet the target."""
    return sum(p <= SEAM_POP_LIMIT for p in pops)


def seam_reading(clip: MotionClip, body: BodyModel, seams: Sequence[int]) -> tuple[float, float]:
    """The clip's seam pop, and the share of its frames away from any seam where the same reading is
    over the target: a seam is only told apart from the motion around it when the second is small."""
    joints = clip_joints(clip, body).numpy()[:, :22]
    pop = seam_pop(joints, seams)
    background = off_seam_pops(joints, seams)
    return float("nan") if pop is None else pop, float(np.mean(background > SEAM_POP_LIMIT))


def seam_pops(model: Odoriko, held: HeldOut, config: ResultsConfig) -> tuple[list[float], list[float]]:
    """The seam readings (`seam_reading`) of `config.seam_walks` held-out walk captions generated
    `SEAM_FRAMES` long on their own bodies: each a request of two windows."""
    pops, backgrounds = [], []
    for sample in held.walks[: config.seam_walks]:
        (clip,) = generate_for(model, sample, [sample.clip.shape], config, num_frames=SEAM_FRAMES)
        pop, background = seam_reading(clip, model.body(clip.shape.gender), window_seams(SEAM_FRAMES))
        pops.append(pop)
        backgrounds.append(background)
    return pops, backgrounds


def physical(
    model: Odoriko,
    held: HeldOut,
    config: ResultsConfig,
    text: Mapping[str, Sequence[MotionClip]] | None,
    dances: Mapping[str, Sequence[MotionClip]] | None,
) -> tuple[list[str], dict[str, Any]]:
    """The section, on the clips the text and dance sections generated (their first repeat, `generate`'s
    default cleanup) beside the real clips they were generated for, and long walks for the seams."""
    rows: dict[str, dict[str, float]] = {}
    document: dict[str, Any] = {"rows": rows}
    measured: dict[str, list[PhysicalMeasures]] = {}
    for task, samples, generated in (("text", held.text_a, text), ("dance", held.dances_a, dances)):
        if generated is None or not samples:
            continue
        for label, clips in {"real": [s.clip for s in samples], **generated}.items():
            measured[f"{task}: {label}"] = _measured(model, clips)
            rows[f"{task}: {label}"] = summarise(measured[f"{task}: {label}"])
    lines = [
        "The clips of the text and dance sections (first repeat; `generate`'s default, the contact cleanup on) "
        "and the held-out real clips they were generated for, on their own bodies. " + LEGEND,
        "",
        *summary_table("row", rows),
    ]
    if f"text: {SHAPE_ROWS[0]}" in measured:
        families = _per_family(held, measured["text: real"], measured[f"text: {SHAPE_ROWS[0]}"])
        if families:
            document["families"] = families
            lines += ["", *_family_lines(families)]
    pops, backgrounds = seam_pops(model, held, config)
    if pops:
        within = within_seam_limit(pops)
        document["seam_pop"] = {
            "frames": SEAM_FRAMES,
            "pops": pops,
            "within_limit": within,
            "off_seam_over_limit": backgrounds,
        }
        lines += [
            "",
            f"Seam pop: {len(pops)} held-out walk captions generated {SEAM_FRAMES / MOTION_FPS:g} s long on their own "
            f"bodies (two windows, seam at frame {', '.join(map(str, window_seams(SEAM_FRAMES)))}); the largest "
            "acceleration within two frames of the seam over the clip's median: "
            + ", ".join(f"{p:.2f}" for p in pops)
            + f" (median {np.median(pops):.2f}); {within} of {len(pops)} within the target of {SEAM_POP_LIMIT:g} ×. "
            f"The same reading away from the seam is over {SEAM_POP_LIMIT:g} × at "
            + ", ".join(f"{100 * b:.0f}" for b in backgrounds)
            + " % of each walk's frames.",
        ]
    return lines, document
