"""Repeats, intervals and markdown: mean ± 1.96 · s / √n over repeats (the paper's form), one table per section."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

Values = dict[str, float]
REPEAT_SEED_STRIDE = 7919
"""Repeat r of a protocol section draws a clip's noise from seed index + r · this (a prime, so no two
clips' seeds meet across repeats)."""
Table = dict[str, dict[str, dict[str, float | int]]]
"""row -> metric -> {mean, ci95, n}."""


def interval(values: Sequence[float]) -> dict[str, float | int]:
    values = [v for v in values if np.isfinite(v)]
    if not values:
        return {"mean": float("nan"), "ci95": float("nan"), "n": 0}
    half = 1.96 * float(np.std(values, ddof=1)) / np.sqrt(len(values)) if len(values) > 1 else float("nan")
    return {"mean": float(np.mean(values)), "ci95": half, "n": len(values)}


def over_repeats(runs: Sequence[dict[str, Values]]) -> dict[str, dict[str, dict[str, float | int]]]:
    return {row: {name: interval([run[row][name] for run in runs]) for name in runs[0][row]} for row in runs[0]}


def cell(value: dict[str, float | int], digits: int = 3) -> str:
    mean, half = value["mean"], value["ci95"]
    if not np.isfinite(mean):
        return "—"
    return f"{mean:.{digits}f}" + (f" ± {half:.{digits}f}" if np.isfinite(half) else "")


def markdown_table(title: str, table: Table, columns: dict[str, str]) -> list[str]:
    rows = [f"| {title} | " + " | ".join(columns.values()) + " |", "|---|" + "---:|" * len(columns)]
    for row, values in table.items():
        rows.append(f"| {row} | " + " | ".join(cell(values[name]) if name in values else "" for name in columns) + " |")
    return rows
