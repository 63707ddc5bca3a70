"""The results protocol's physical section: its rows, columns, families and seam pops."""

from __future__ import annotations

import json

import numpy as np
import pytest
from training_fixtures import TINY_MODEL

from odoriko_core.evaluation.results import ResultsConfig, collect
from odoriko_core.evaluation.results.physical import COLUMNS, physical, summarise, summary_table
from odoriko_core.evaluation.results.reader import SHAPE_ROWS
from odoriko_core.motion.physical import PhysicalMeasures
from odoriko_core.pipeline import Odoriko

SHUFFLED = "true shape, shuffled music"


def _measures(float_cm: float, penetration_cm: float, skate: float = 0.1) -> PhysicalMeasures:
    return PhysicalMeasures(
        skate=skate,
        float_cm=float_cm,
        hover=0.0,
        penetration_cm=penetration_cm,
        jitter_cm=1.0,
        peak_joint_speed_ms=3.0,
        seam_pop=None,
    )


def test_summary_takes_medians_shares_over_the_limits_and_the_lowest_vertex() -> None:
    rows = [_measures(0.2, 0.0), _measures(0.4, -0.7, skate=float("nan")), _measures(1.0, 0.1, skate=0.3)]
    summary = summarise(rows)
    assert list(summary) == list(COLUMNS)
    assert summary["clips"] == 3 and summary["float_cm"] == pytest.approx(0.4)
    assert summary["floating"] == pytest.approx(100 / 3) and summary["under_floor"] == pytest.approx(100 / 3)
    assert summary["lowest_cm"] == pytest.approx(-0.7)
    assert summary["skate"] == pytest.approx(20.0)  # a clip without flat feet drops out of the median
    header, rule, row = summary_table("row", {"a": summary})
    assert header.count("|") == len(COLUMNS) + 2 and rule.count("---:") == len(COLUMNS)
    assert row.startswith("| a | 3 | 0.40 | 33 |")


@pytest.fixture(scope="module")
def section() -> tuple[list[str], dict]:
    """The section on a few held-out conditions, the real clips standing in for each generated row (so
    every row's figures are known), and two 14 s walks from a tiny untrained model for the seam pop."""
    config = ResultsConfig(captions=4, dances=2, walks=2, estimations=0, seam_walks=2, steps=2)
    held = collect(config)
    text = {row: [s.clip for s in held.text_a] for row in SHAPE_ROWS}
    dances = {row: [s.clip for s in held.dances_a] for row in (*SHAPE_ROWS, SHUFFLED)}
    return physical(Odoriko.untrained(TINY_MODEL), held, config, text, dances)


def test_physical_section_has_the_real_and_every_generated_row(section: tuple[list[str], dict]) -> None:
    lines, document = section
    rows = document["rows"]
    expected = [f"text: {row}" for row in ("real", *SHAPE_ROWS)] + [
        f"dance: {row}" for row in ("real", *SHAPE_ROWS, SHUFFLED)
    ]
    assert list(rows) == expected
    assert all(list(row) == list(COLUMNS) for row in rows.values())
    assert rows["text: real"] == rows["text: true shape"] and rows["dance: real"] == rows[f"dance: {SHUFFLED}"]
    assert rows["text: real"]["clips"] == 4 and rows["dance: real"]["clips"] == 2
    assert all(np.isfinite(row[name]) for row in rows.values() for name in ("float_cm", "lowest_cm", "peak_ms"))
    assert "| row | clips | float (cm) |" in "\n".join(lines)
    for family, pair in document["families"].items():
        assert pair["real"] == pair["generated"], family
    json.dumps(document)


def test_physical_section_measures_the_seam_of_long_walks(section: tuple[list[str], dict]) -> None:
    lines, document = section
    seams = document["seam_pop"]
    assert seams["frames"] == 280 and len(seams["pops"]) == 2
    assert all(np.isfinite(p) and p > 0 for p in seams["pops"])
    assert seams["within_limit"] == sum(p <= 2.0 for p in seams["pops"])
    assert len(seams["off_seam_over_limit"]) == 2 and all(0 <= b <= 1 for b in seams["off_seam_over_limit"])
    assert "Seam pop: 2 held-out walk captions generated 14 s long" in lines[-1]


def _steady_walk(frames: int = 120) -> np.ndarray:
    """(T, 22, 3) joints swinging with one period: an acceleration with a median well above zero."""
    t = np.arange(frames)[:, None, None]
    return np.concatenate([np.sin(2 * np.pi * t / 20 + np.arange(22)[None, :, None]) * 0.05] * 3, axis=-1)


def test_seam_pop_reads_a_cut_and_the_background_reads_the_motion_around_it() -> None:
    from odoriko_core.motion.physical import off_seam_pops, seam_pop

    joints = _steady_walk()
    assert seam_pop(joints, []) is None
    smooth = seam_pop(joints, [60])
    assert smooth is not None and 1.0 <= smooth <= 1.7  # a sine's peak over its median |Δ²|: π/2
    cut = joints.copy()
    cut[60:] += 0.05  # two windows that do not meet: a step of 5 cm at frame 60
    popped = seam_pop(cut, [60])
    assert popped is not None and popped > 5
    background = off_seam_pops(cut, [60])
    assert len(background) == 120 - 2 * 10 - 19 and background.max() <= 1.7  # the cut is not in it
    heel_strike = joints.copy()
    heel_strike[30] += 0.05  # a spike of one frame away from the seam shows in the background only
    assert seam_pop(heel_strike, [90]) <= 1.7 and off_seam_pops(heel_strike, [90]).max() > 5
