"""Table 5 over sampling seeds: does a checkpoint keep the corpus's female/male direction of HEA, HSA and
MCD on walks and dances from seed to seed, and how far are its F/M ratios from the corpus's?

The generator issue's target: the corpus's direction on all three measures in at least 4 of 5 seeds, and
each F/M ratio within ±0.2 of the corpus's. `odoriko evaluate` measures one seed (its walks and its
first repeat's dances); seed 0 here is exactly that seed, so its row reproduces the protocol's Table 5.
Seed k draws every clip's noise as the protocol's repeat k does (`REPEAT_SEED_STRIDE`).

    python -m benchmarks.table5_seeds --checkpoint assets/checkpoints/demo --seeds 5
    python -m benchmarks.table5_seeds --dances 192 --seeds 0   # the corpus's own ratios on 192 dances

`--walks` and `--dances` above the protocol's 48 draw further held-out clips (the first 48 are the
protocol's): the corpus's own dance direction is not settled on 48 (docs/training.md).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from odoriko_core.evaluation.demo_protocol import generate_for
from odoriko_core.evaluation.evaluators import EvaluatorSet
from odoriko_core.evaluation.features import ReferenceSkeleton
from odoriko_core.evaluation.results import ResultsConfig
from odoriko_core.evaluation.results.heldout import collect
from odoriko_core.evaluation.results.music import TABLE5_MEASURES, direction_verdict, female_male
from odoriko_core.evaluation.results.reader import Reader
from odoriko_core.evaluation.results.tables import REPEAT_SEED_STRIDE
from odoriko_core.pipeline import Odoriko

RATIO_TOLERANCE = 0.2


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", default=None, help="checkpoint folder (default: the shipped demo)")
    parser.add_argument("--evaluators", default="assets/evaluators")
    parser.add_argument("--seeds", type=int, default=5, help="sampling seeds (0: the corpus's row alone)")
    parser.add_argument("--first-seed", type=int, default=0, help="the first of them (to add seeds to a run)")
    parser.add_argument("--walks", type=int, default=ResultsConfig.walks, help="held-out walks (the protocol's)")
    parser.add_argument("--dances", type=int, default=ResultsConfig.dances, help="held-out dances (the protocol's)")
    parser.add_argument("--guidance", type=float, default=ResultsConfig.guidance, help="classifier-free guidance scale")
    parser.add_argument("--guidance-min-timestep", type=int, default=ResultsConfig.guidance_min_timestep)
    parser.add_argument(
        "--shape-guidance",
        action=argparse.BooleanOptionalAction,
        default=ResultsConfig.shape_guidance,
        help="the unconditional pass without the shape (default: the pipeline's)",
    )
    args = parser.parse_args()
    if args.seeds < 0 or args.first_seed < 0:
        parser.error("--seeds and --first-seed must be at least 0")

    model = Odoriko.from_pretrained(args.checkpoint)
    reader = Reader(model, EvaluatorSet.load(Path(args.evaluators)), ReferenceSkeleton())
    config = ResultsConfig(
        walks=args.walks,
        dances=args.dances,
        captions=0,
        estimations=0,
        guidance=args.guidance,
        guidance_min_timestep=args.guidance_min_timestep,
        shape_guidance=args.shape_guidance,
    )
    held = collect(config)
    sets = {"walks": held.walks, "dances": held.dances_a}
    real = {
        motion: female_male(reader, samples, [s.clip for s in samples], walking=motion == "walks")
        for motion, samples in sets.items()
    }
    print(
        f"checkpoint {args.checkpoint or 'shipped demo'}; {len(held.walks)} walks, {len(held.dances_a)} dances; "
        f"guidance {config.guidance} from t ≥ {config.guidance_min_timestep}"
        f"{', shape guided' if config.shape_guidance else ''}; {config.steps} steps"
    )
    header = " | ".join(f"{m} {n}" for m in sets for n in TABLE5_MEASURES)
    print(f"\n| seed | {header} | directions kept | within ±{RATIO_TOLERANCE} | seconds |")
    print("|---|" + "---:|" * (2 * len(TABLE5_MEASURES) + 3))
    print("| corpus | " + " | ".join(f"{real[m][n]['ratio']:.3f}" for m in sets for n in TABLE5_MEASURES) + " | | | |")
    all_kept = {motion: 0 for motion in sets}
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        started = time.perf_counter()
        cells, kept, close = [], 0, 0
        for motion, samples in sets.items():
            clips = [
                generate_for(model, s, [s.clip.shape], config, seed=s.index + REPEAT_SEED_STRIDE * seed)[0]
                for s in samples
            ]
            generated = female_male(reader, samples, clips, walking=motion == "walks")
            verdicts = [
                direction_verdict(n, real[motion][n]["ratio"], generated[n]["ratio"])[0] for n in TABLE5_MEASURES
            ]
            distances = [abs(generated[n]["ratio"] - real[motion][n]["ratio"]) for n in TABLE5_MEASURES]
            all_kept[motion] += all(verdicts)
            kept += sum(bool(v) for v in verdicts)
            close += sum(d <= RATIO_TOLERANCE for d in distances)
            marks = [{True: "", False: " ✗", None: " ?"}[v] for v in verdicts]
            cells += [f"{generated[n]['ratio']:.3f}{m}" for n, m in zip(TABLE5_MEASURES, marks, strict=True)]
        seconds = time.perf_counter() - started
        print(f"| {seed} | " + " | ".join(cells) + f" | {kept} of 6 | {close} of 6 | {seconds:.0f} |", flush=True)
    print()
    if args.seeds:
        for motion, count in all_kept.items():
            print(f"- {motion}: all three directions the corpus's in {count} of {args.seeds} seeds (target: 4 of 5)")
    print("(✗: the F/M ratio on the other side of 1 from the corpus's; ?: a gender without clips)")


if __name__ == "__main__":
    main()
