"""Checkpoints side by side: the headline figures of several `odoriko evaluate` results.json files.

Each column is one results.json (name=path); each row one figure of the true-shape generation (or the
estimation with the estimated shape), with the corpus's own value (the first file's "real" row) beside
it. The physical rows are missing (blank) in results written before that section existed. The last rows
are Table 5's female/male ratios of the hip rules, on walks and on dances. Compare
quick runs with quick runs: the quick protocol draws fewer samples and one repeat.

    python benchmarks/compare_results.py shipped=runs/shipped_quick/results.json k4=runs/k4_eval/results.json
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

ROWS: list[tuple[str, tuple[str, ...], str]] = [
    ("R-Precision@3 (text)", ("text_to_motion", "rows", "{row}", "r3", "mean"), "higher"),
    ("FID (text)", ("text_to_motion", "rows", "{row}", "fid", "mean"), "lower"),
    ("action-family accuracy", ("text_to_motion", "rows", "{row}", "family_acc", "mean"), "higher"),
    ("Gender Acc (text, true shape)", ("text_to_motion", "rows", "{row}", "gender_acc", "mean"), "higher"),
    ("β-bin Acc (text)", ("text_to_motion", "rows", "{row}", "bin_acc", "mean"), "higher"),
    ("β MAE (text)", ("text_to_motion", "rows", "{row}", "beta_mae", "mean"), "lower"),
    ("Gender Acc, canonical shape", ("text_to_motion", "rows", "canonical shape", "gender_acc", "mean"), "lower"),
    ("FID_k (dance)", ("music_to_dance", "rows", "{row}", "fid_k", "mean"), "lower"),
    ("FID_g (dance)", ("music_to_dance", "rows", "{row}", "fid_g", "mean"), "lower"),
    ("beat hits, real music", ("music_to_dance", "rows", "{row}", "hits", "mean"), "higher"),
    ("beat hits, shuffled music", ("music_to_dance", "rows", "true shape, shuffled music", "hits", "mean"), ""),
    ("beat margin over shuffled, paired per dance", ("music_to_dance", "beat_margin", "margin"), "higher"),
    ("its standard error", ("music_to_dance", "beat_margin", "standard_error"), ""),
    ("Gender Acc (dance, true shape)", ("music_to_dance", "rows", "{row}", "gender_acc", "mean"), "higher"),
    ("float cm (text)", ("physical", "rows", "text: {row}", "float_cm"), "lower"),
    ("flat-foot skate % (text)", ("physical", "rows", "text: {row}", "skate"), "near real"),
    ("float cm (dance)", ("physical", "rows", "dance: {row}", "float_cm"), "lower"),
    ("estimation MPJPE, estimated shape (mm)", ("estimation", "rows", "estimated shape", "mpjpe", "mean"), "lower"),
    ("estimation PA-MPJPE (mm)", ("estimation", "rows", "estimated shape", "pa_mpjpe", "mean"), "lower"),
    ("estimated gender correct", ("estimation", "gender_accuracy"), "higher"),
    ("estimated β MAE", ("estimation", "beta_mae"), "lower"),
    *(
        (f"{what}' F/M of {rule} (Table 5)", ("biomechanics", f"{what}/{{side}}", rule, "ratio"), "near real")
        for what in ("walks", "dances")
        for rule in ("HEA", "HSA", "MCD")
    ),
]


def _value(document: dict[str, Any], path: tuple[str, ...], row: str) -> float | None:
    value: Any = document
    for key in path:
        key = key.format(row=row, side="real" if row == "real" else "generated")
        if not isinstance(value, dict) or key not in value:
            return None
        value = value[key]
    return float(value) if isinstance(value, int | float) and math.isfinite(value) else None


def table(results: dict[str, dict[str, Any]]) -> str:
    first = next(iter(results.values()))
    lines = [
        "| figure | real | " + " | ".join(results) + " | better |",
        "|---|---:|" + "---:|" * len(results) + "---|",
    ]
    for label, path, better in ROWS:
        real = _value(first, path, "real") if any("{" in key for key in path) else None
        cells = [_value(document, path, "true shape") for document in results.values()]
        shown = ["" if cell is None else f"{cell:.3f}" for cell in cells]
        lines.append(f"| {label} | {'' if real is None else f'{real:.3f}'} | " + " | ".join(shown) + f" | {better} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("results", nargs="+", help="name=path/to/results.json")
    args = parser.parse_args()
    results = {}
    for item in args.results:
        name, _, path = item.rpartition("=")  # the last "=": a name may hold one (k=4)
        results[name or path] = json.loads(Path(path).read_text())
    print(table(results))


if __name__ == "__main__":
    main()
