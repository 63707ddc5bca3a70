"""The shape-rule table alone (generator against corpus), as `odoriko evaluate` writes it in its "Shape rules"
section: every rule of docs/corpus.md, two bodies under one condition from the same noise, over seeds.

    python benchmarks/shape_rules_table.py --checkpoint assets/checkpoints/demo --seeds 5 --threads 1
    python benchmarks/shape_rules_table.py --seeds 5 --json runs/shape_rules.json
    python benchmarks/shape_rules_table.py --seeds 10 --raw --json runs/shape_rules_raw.json   # no cleanup

The sampling settings are the protocol's (`ResultsConfig`), so seeds 0..n-1 here give the section that
`odoriko evaluate` writes with `shape_rule_seeds = n` (5 in `--quick`, 10 in the full protocol).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import torch

from odoriko_core.evaluation.results import ResultsConfig
from odoriko_core.evaluation.results.rules import SHAPE_RULES_TITLE, shape_rules
from odoriko_core.pipeline import Odoriko


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", default=None, help="checkpoint folder (default: the shipped demo)")
    parser.add_argument("--seeds", type=int, default=5, help="sampling seeds 0..n-1")
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    parser.add_argument("--json", default=None, help="also write the section's numbers here")
    parser.add_argument("--guidance", type=float, default=None, help="guidance scale (default: the protocol's)")
    parser.add_argument(
        "--shape-guidance",
        choices=("on", "off"),
        default=None,
        help="keep the body out of guidance's unconditional pass (on) or in it (off); default: the protocol's",
    )
    parser.add_argument("--raw", action="store_true", help="the network's motion, without the contact cleanup")
    args = parser.parse_args()
    if args.seeds < 1:
        parser.error("--seeds must be at least 1")
    torch.set_num_threads(args.threads)

    started = time.perf_counter()
    model = Odoriko.from_pretrained(args.checkpoint)
    config = dataclasses.replace(ResultsConfig(), shape_rule_seeds=args.seeds, raw=args.raw)
    if args.guidance is not None:
        config = dataclasses.replace(config, guidance=args.guidance)
    if args.shape_guidance is not None:
        config = dataclasses.replace(config, shape_guidance=args.shape_guidance == "on")
    lines, document = shape_rules(model, config)
    seconds = time.perf_counter() - started
    print(f"### {SHAPE_RULES_TITLE}\n\n" + "\n".join(lines) + f"\n\n({seconds:.0f} s)")
    if args.json:
        Path(args.json).write_text(json.dumps(document, indent=1, sort_keys=True, default=float) + "\n")


if __name__ == "__main__":
    main()
