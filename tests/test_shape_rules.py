"""The shape-rule table: one list of comparisons read the same way on the corpus and on a generator."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest
from training_fixtures import TINY_MODEL

from odoriko_core.body import Shape
from odoriko_core.evaluation.results import ResultsConfig
from odoriko_core.evaluation.results.rules import report_document, report_lines
from odoriko_core.evaluation.shape_rules import (
    COMPARISONS,
    JUMP,
    WALK,
    Comparison,
    RuleRow,
    corpus_rules,
    generate_performed,
    rotation_distance,
    shape_rule_report,
    sign_agreement,
)
from odoriko_core.motion.biomechanics import jump_apex, stride_times
from odoriko_core.pipeline import Odoriko

CORPUS_DOC = Path(__file__).resolve().parents[1] / "docs" / "corpus.md"
TINY_SAMPLING = dataclasses.replace(ResultsConfig(), steps=2)


def _documented_rows() -> list[tuple[str, str, str]]:
    """(comparison, expected, measured) of every measured row of docs/corpus.md's shape-rule table."""
    section = CORPUS_DOC.read_text().split("## Shape rules", 1)[1].split("\n## ", 1)[0]
    rows = []
    for line in section.splitlines():
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        if len(cells) == 6 and re.fullmatch(r"\d+\.\d{3}", cells[4]):
            rows.append((cells[2], cells[3], cells[4]))
    return rows


def test_the_corpus_side_reproduces_the_documented_table() -> None:
    """docs/corpus.md's expected and measured columns are what the comparisons read on the corpus, row by row."""
    rows = corpus_rules()
    documented = _documented_rows()
    assert len(documented) == len(rows) == len(COMPARISONS)
    for row, (bodies, expected, measured) in zip(rows, documented, strict=True):
        assert bodies.endswith(row.comparison.bodies), (bodies, row.comparison.bodies)
        assert (f"{row.expected:.3f}" if np.isfinite(row.expected) else "> 1") == expected, row
        assert f"{row.corpus:.3f}" == measured, row


def test_comparisons_name_their_bodies() -> None:
    labels = {c.bodies for c in COMPARISONS}
    assert {"female β0 −2 / +2", "male β1 +2 / −2", "female / male, β = 0"} <= labels
    odd = Comparison("x", Shape("female").with_beta(1, 2.0), Shape("male"), WALK, "speed")
    assert odd.bodies == "female β1 +2 / male β = 0" and np.isnan(odd.expected)


def test_sign_agreement_counts_seeds_on_the_corpus_side_of_one() -> None:
    assert sign_agreement(1.2, [1.1, 0.9, float("nan"), 1.0, 1.5]) == 2
    assert sign_agreement(0.8, [0.9, 1.1, 0.7]) == 2
    assert sign_agreement(1.0, [1.1, 0.9]) == 0  # a corpus without an effect has no side
    row = RuleRow(COMPARISONS[0], 1.1, 1.2, (1.1, 1.3, float("nan")))
    assert row.mean == pytest.approx(1.2) and row.effect == pytest.approx(1.0)
    assert row.agreement == 2 and row.summary["n"] == 2 and row.sd == pytest.approx(np.std([1.1, 1.3], ddof=1))
    assert RuleRow(COMPARISONS[0], 1.1, 1.2, (1.0, 1.0)).effect == pytest.approx(0.0)
    assert RuleRow(COMPARISONS[0], 1.1, 1.2, (0.9,)).effect == pytest.approx(-0.5)


def _standing(frames: int) -> np.ndarray:
    joints = np.zeros((frames, 22, 3))
    joints[:, 0, 2] = 0.9
    joints[:, [7, 8, 10, 11], 2] = 0.08
    return joints


def test_jump_apex_is_the_flight_over_the_take_off_height() -> None:
    joints = _standing(40)
    push = np.array([0.0, 0.05, 0.08])  # the legs extend: pelvis up, feet still down
    flight = 0.08 + np.array([0.12, 0.2, 0.22, 0.2, 0.12])  # feet off the floor
    joints[10:13, 0, 2] += push
    joints[13:18, 0, 2] += flight
    joints[13:18, [7, 8, 10, 11], 2] += flight[:, None]
    assert jump_apex(joints) == pytest.approx(0.22)  # apex 0.9 + 0.3 over take-off 0.9 + 0.08
    joints[5:10, [7, 8, 10, 11], 2] += 0.2  # feet up while crouched: counted from standing instead
    joints[5:10, 0, 2] -= 0.1
    joints[10:13, [7, 8, 10, 11], 2] += 0.2
    assert jump_apex(joints) == pytest.approx(0.30)
    assert np.isnan(jump_apex(_standing(40)))


def test_stride_times_are_seconds_between_plants_of_one_foot() -> None:
    joints = _standing(200)
    t = np.arange(200)
    for side, offset in ((7, 0), (8, 10)):  # each foot lifts 4 frames in every 20
        joints[:, side, 2] += 0.1 * (((t + offset) % 20) < 4)
    np.testing.assert_allclose(stride_times(joints, fps=20.0), 1.0)


def test_rotation_distance_is_the_mean_geodesic_angle() -> None:
    a = np.zeros((3, 22, 3))
    b = a.copy()
    b[:, 0] = [0.0, 0.0, np.radians(44.0)]  # one of 22 joints turned by 44°
    assert rotation_distance(a, b) == pytest.approx(2.0)


@pytest.fixture(scope="module")
def tiny() -> Odoriko:
    return Odoriko.untrained(TINY_MODEL)


def test_bodies_share_the_noise_whatever_the_batch(tiny: Odoriko) -> None:
    female, male = Shape("female"), Shape("male")
    both = generate_performed(tiny, JUMP, [female, male], [3], TINY_SAMPLING)
    alone = generate_performed(tiny, JUMP, [female], [3], TINY_SAMPLING)
    # Same noise, so the same motion up to the rounding of a batch of two against one.
    np.testing.assert_allclose(both[female, 3].rotations, alone[female, 3].rotations, rtol=1e-3, atol=1e-4)
    assert not np.allclose(both[female, 3].rotations, both[male, 3].rotations)


def test_the_generator_table_runs_end_to_end(tiny: Odoriko) -> None:
    """Every row of the table with one ratio per seed, the checks beside it, markdown and JSON."""
    report = shape_rule_report(tiny, TINY_SAMPLING, seeds=[0, 1], with_travel=False)
    assert [row.comparison for row in report.rows] == list(COMPARISONS)
    assert all(len(row.generated) == 2 and row.agreement <= 2 for row in report.rows)
    assert set(report.rotation_distance) == {"corpus", "generated"}
    assert all(d["n"] > 0 for source in report.rotation_distance.values() for d in source.values())
    lines = report_lines(report)
    header = next(line for line in lines if line.startswith("| rule |"))
    for column in ("expected", "corpus", "generated, mean (min–max)", "SD", "agreement", "effect"):
        assert f"| {column} |" in header
    assert sum(line.startswith("| R") for line in lines) == len(COMPARISONS)
    assert any("/2 |" in line for line in lines if line.startswith("| R1 cadence"))
    document = json.loads(json.dumps(report_document(report), default=float))
    assert len(document["rows"]) == len(COMPARISONS) and document["seeds"] == [0, 1]
    assert {"corpus", "generated"} == set(document["stride_time_cv"])
