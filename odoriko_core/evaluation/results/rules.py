"""The shape-rule table, generator against corpus, as a results section (markdown lines and its dictionary)."""

from __future__ import annotations

from typing import Any

import numpy as np

from odoriko_core.evaluation.results.heldout import ResultsConfig
from odoriko_core.evaluation.shape_rules import COMPARISONS, FPS, GAITS, ShapeRuleReport, shape_rule_report
from odoriko_core.pipeline import Odoriko

SHAPE_RULES_TITLE = "Shape rules (generator vs corpus)"


def _number(value: float, digits: int = 3) -> str:
    return f"{value:.{digits}f}" if np.isfinite(value) else "—"


def _span(summary: dict[str, float | int], digits: int = 3) -> str:
    if not summary["n"]:
        return "—"
    return f"{summary['mean']:.{digits}f} ({summary['min']:.{digits}f}–{summary['max']:.{digits}f})"


def _performances() -> str:
    described = []
    for p in dict.fromkeys(c.performance for c in COMPARISONS):
        asked = f'"{p.text}"' if p.text else f"music only ({p.music}, from its start)"
        where = "its steady middle" if p.locomotion else "the whole clip"
        described.append(f"{p.name}: {asked}, {p.frames / FPS:g} s, measured on {where}")
    text = "; ".join(described)
    return text[:1].upper() + text[1:]


def report_lines(report: ShapeRuleReport) -> list[str]:
    seeds = f"seeds {report.seeds[0]}–{report.seeds[-1]}" if len(report.seeds) > 1 else f"seed {report.seeds[0]}"
    lines = [
        "Each row of docs/corpus.md's shape-rule table read from generated joints by the code that reads it from "
        "the corpus (`odoriko_core/evaluation/shape_rules.py`): both bodies under the same condition from the same "
        f"initial noise, {seeds}. {_performances()}. Walks: HEA/HSA/MCD in the treadmill frame; jumps: the "
        "flight height of the first jump. Corpus: the same performance by the corpus's generators, one stream "
        "for both bodies. Agreement: seeds whose ratio lies on the corpus's side of 1. Effect: (generated mean "
        "− 1) / (corpus − 1), 1 where the generator shows the corpus's effect, 0 where shape changes nothing.",
        "",
        "| rule | comparison | expected | corpus | generated, mean (min–max) | SD | agreement | effect |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for row in report.rows:
        expected = _number(row.expected) if np.isfinite(row.expected) else "> 1"
        lines.append(
            f"| {row.comparison.rule} | {row.comparison.bodies} | {expected} | {row.corpus:.3f} | "
            f"{_span(row.summary)} | {_number(row.sd)} | {row.agreement}/{len(row.generated)} | "
            f"{_number(row.effect, 2)} |"
        )
    met = [row for row in report.rows if row.meets_target]
    lines += [
        "",
        f"Rows with the corpus's direction in ≥ 80 % of the seeds and an effect of 0.7–1.3: {len(met)} of "
        f"{len(report.rows)}"
        + (f" ({', '.join(f'{r.comparison.rule}, {r.comparison.bodies}' for r in met)})." if met else "."),
    ]
    lines += [
        "",
        "Joint-rotation distance: the mean geodesic angle (degrees) between two walks' rotations, over the root "
        "orientation and the 21 body joints and every frame. Shape: the β0 −2 and +2 bodies of each gender on "
        "one seed (corpus: one stream of the walk family that walks straight forward); seeds: one of those "
        "bodies on two consecutive seeds (corpus: two such streams).",
        "",
        "| source | β0 −2 / +2, same seed | one body, two seeds | shape / seed |",
        "|---|---:|---:|---:|",
    ]
    for source, distances in report.rotation_distance.items():
        shape, seed = distances.values()
        lines.append(
            f"| {source} | {_span(shape, 1)} | {_span(seed, 1)} | {_number(shape['mean'] / seed['mean'], 2)} |"
        )
    lines += [
        "",
        "Stride-time variability: SD / mean of the stride durations (successive plants of one foot, both feet "
        "pooled; the gait parameters' plant detector) on each walk's steady middle. Corpus: the straight walks of "
        "the rule rows' bodies and the forward walks above; their gaits are periodic, so what is left is the "
        f"plants' rounding to whole frames at {FPS:g} fps.",
        "",
        "| source | walks | stride-time CV, mean (min–max) |",
        "|---|---:|---:|",
        *(f"| {source} | {cv['n']} | {_span(cv)} |" for source, cv in report.stride_cv.items()),
    ]
    if report.travel:
        lines += [
            "",
            "Travel: the pelvis's ground-plane distance from the first frame to the last, of every body of the walk "
            "rows, corpus (straight gait at normal manner) against generated ("
            + ", ".join(f'"{g.text}"' for g in GAITS)
            + f", {GAITS[0].frames / FPS:g} s). Correlation: over the bodies, corpus travel against the mean "
            "generated travel.",
            "",
            "| gait | corpus (m), mean (min–max) | generated (m), mean (min–max) | generated / corpus | correlation |",
            "|---|---:|---:|---:|---:|",
        ]
        for name, travelled in report.travel.items():
            corpus, generated = travelled["corpus"], travelled["generated"]
            lines.append(
                f"| {name} | {_span(corpus, 2)} | {_span(generated, 2)} | "
                f"{_number(generated['mean'] / corpus['mean'], 2)} | {_number(travelled['correlation'], 2)} |"
            )
    return lines


def report_document(report: ShapeRuleReport) -> dict[str, Any]:
    return {
        "seeds": report.seeds,
        "rows": [row.as_dict() for row in report.rows],
        "rotation_distance_deg": report.rotation_distance,
        "stride_time_cv": report.stride_cv,
        "travel_m": report.travel,
    }


def shape_rules(model: Odoriko, config: ResultsConfig) -> tuple[list[str], dict[str, Any]]:
    """The section: every shape rule generated from `config.shape_rule_seeds` seeds, beside the corpus."""
    report = shape_rule_report(model, config, seeds=range(config.shape_rule_seeds))
    return report_lines(report), report_document(report)
