"""The protocol's music-to-dance section alone: its tables and the beat margin over shuffled music,
paired per dance with its standard error, in a fifth of the full protocol's time. For reading a
checkpoint's dances (or one already evaluated before the margin was reported) without the rest.

The rows are exactly `odoriko evaluate`'s music section for the same config (`music_to_dance` on the
same held-out dances and noise); `--quick` takes the quick protocol's dances and one repeat.

    python -m benchmarks.dance_section --checkpoint assets/checkpoints/demo
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from odoriko_core.evaluation.evaluators import EvaluatorSet
from odoriko_core.evaluation.features import ReferenceSkeleton
from odoriko_core.evaluation.results import ResultsConfig
from odoriko_core.evaluation.results.heldout import collect
from odoriko_core.evaluation.results.music import music_to_dance
from odoriko_core.evaluation.results.reader import Reader
from odoriko_core.pipeline import Odoriko


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", default=None, help="checkpoint folder (default: the shipped demo)")
    parser.add_argument("--evaluators", type=Path, default=Path("assets/evaluators"))
    parser.add_argument("--quick", action="store_true", help="the quick protocol's dances, one repeat")
    parser.add_argument("--seed", type=int, default=0, help="the corpus seed (1: the validation conditions)")
    args = parser.parse_args()

    base = ResultsConfig.quick() if args.quick else ResultsConfig()
    config = ResultsConfig(
        dances=base.dances,
        repeats=base.repeats,
        captions=0,
        walks=0,
        estimations=0,
        sampler_captions=0,
        corpus_seed=args.seed,
    )
    model = Odoriko.from_pretrained(args.checkpoint)
    reader = Reader(model, EvaluatorSet.load(args.evaluators), ReferenceSkeleton())
    held = collect(config)
    started = time.perf_counter()
    lines, _, _ = music_to_dance(reader, held, config)
    print(
        f"checkpoint {args.checkpoint or 'shipped demo'}; corpus seed {config.corpus_seed}; guidance "
        f"{config.guidance} from t ≥ {config.guidance_min_timestep}; {config.steps} steps; "
        f"{time.perf_counter() - started:.0f} s\n"
    )
    print("\n".join(lines))


if __name__ == "__main__":
    main()
