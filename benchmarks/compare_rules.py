"""Shape-rule tables side by side: the generated mean ratio, sign agreement and effect of each rule in
several `shape_rules_table.py --json` (or `odoriko evaluate`'s shape_rules) files, beside the corpus's.

    python benchmarks/compare_rules.py shipped=runs/levers/shipped_default.json new=runs/levers/new.json
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

SHAPE, SEED = "β0 −2 / +2, same seed", "one body, two seeds"


def _load(path: Path) -> dict[str, Any]:
    document = json.loads(path.read_text())
    return document.get("shape_rules", document)  # a whole results.json, or the section alone


def _cell(row: dict[str, Any]) -> str:
    effect = row["effect"]
    mark = " ✓" if row.get("meets_target") else ""
    effect_text = f"{effect:+.2f}" if math.isfinite(effect) else "—"
    return f"{row['mean']:.3f} {row['agreement']}/{row['seeds']} {effect_text}{mark}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("tables", nargs="+", help="name=path of a shape-rule JSON")
    args = parser.parse_args()
    named = [table.split("=", 1) if "=" in table else (Path(table).stem, table) for table in args.tables]
    documents = [(name, _load(Path(path))) for name, path in named]
    print("| rule | comparison | corpus | " + " | ".join(f"{n}: mean, agreement, effect" for n, _ in documents) + " |")
    print("|---|---|---:|" + "---:|" * len(documents))
    first = documents[0][1]
    for index, row in enumerate(first["rows"]):
        cells = [_cell(document["rows"][index]) for _, document in documents]
        print(f"| {row['rule']} | {row['comparison']} | {row['corpus']:.3f} | " + " | ".join(cells) + " |")
    met = [sum(r.get("meets_target", False) for r in d["rows"]) for _, d in documents]
    print("| rows meeting the bar | | | " + " | ".join(f"{m} of {len(first['rows'])}" for m in met) + " |")

    def distances(source: dict[str, Any]) -> str:
        return f"{source[SHAPE]['mean']:.1f} / {source[SEED]['mean']:.1f}"

    cells = [distances(document["rotation_distance_deg"]["generated"]) for _, document in documents]
    corpus = distances(first["rotation_distance_deg"]["corpus"])
    print(f"| joint-rotation distance (deg), shape / seed | | {corpus} | " + " | ".join(cells) + " |")
    cvs = [f"{d['stride_time_cv']['generated']['mean']:.3f}" for _, d in documents]
    print(f"| stride-time CV | | {first['stride_time_cv']['corpus']['mean']:.3f} | " + " | ".join(cvs) + " |")


if __name__ == "__main__":
    main()
