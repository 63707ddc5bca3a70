"""Why do generated dances reverse the corpus's female/male direction of HEA, HSA and MCD while walks keep
it? Table 5 compares gender means, which mix the gender's style with the body's size (male bodies are
larger on average). This probe separates the two: per clip, each measure is fitted by least squares as
a + b·female + c·β0 + d·β1 (β0 the overall size, β1 the girth), for the real and the generated clips of
the protocol's held-out walks and dances (true shape, the protocol's first-repeat noise, so the means
are Table 5's). If the generated dances' gender term has the real one's sign but their size term is
far larger, the reversal is size leaking into the dance, not a lost gender style.

    python -m benchmarks.probes.dance_shape_effects --checkpoint assets/checkpoints/demo
    python -m benchmarks.probes.dance_shape_effects --dances 192 --real-only   # the corpus's own effect

The held-out conditions are drawn past the training corpus's indices without limit, so `--dances` and
`--walks` can ask for several times the protocol's 48 (the first 48 are the protocol's): a gender
effect of one standard error on 48 clips is two on 192.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from odoriko_core.evaluation.demo_protocol import generate_for
from odoriko_core.evaluation.evaluators import EvaluatorSet
from odoriko_core.evaluation.features import ReferenceSkeleton
from odoriko_core.evaluation.results import ResultsConfig
from odoriko_core.evaluation.results.heldout import Condition, collect
from odoriko_core.evaluation.results.music import TABLE5_MEASURES
from odoriko_core.evaluation.results.reader import Reader
from odoriko_core.motion import MotionClip
from odoriko_core.motion.biomechanics import hip_excursion
from odoriko_core.pipeline import Odoriko

TERMS = ("intercept", "female", "β0", "β1")


def _fit(values: np.ndarray, samples: list[Condition]) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares coefficients of `TERMS` and their standard errors."""
    design = np.array(
        [[1.0, s.clip.shape.gender == "female", s.clip.shape.betas[0], s.clip.shape.betas[1]] for s in samples]
    )
    coefficients, *_ = np.linalg.lstsq(design, values, rcond=None)
    residual = values - design @ coefficients
    variance = residual @ residual / max(len(values) - design.shape[1], 1)
    errors = np.sqrt(np.diag(variance * np.linalg.inv(design.T @ design)))
    return coefficients, errors


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", default=None, help="checkpoint folder (default: the shipped demo)")
    parser.add_argument("--evaluators", type=Path, default=Path("assets/evaluators"))
    parser.add_argument("--walks", type=int, default=ResultsConfig.walks, help="held-out walks (the protocol's)")
    parser.add_argument("--dances", type=int, default=ResultsConfig.dances, help="held-out dances (the protocol's)")
    parser.add_argument("--real-only", action="store_true", help="fit the corpus's clips only (no generation)")
    args = parser.parse_args()
    if args.walks < 5 or args.dances < 5:
        parser.error("--walks and --dances need at least 5 clips for the four-term fit")
    config = ResultsConfig(captions=0, estimations=0, walks=args.walks, dances=args.dances)
    model = Odoriko.from_pretrained(args.checkpoint)
    reader = Reader(model, EvaluatorSet.load(args.evaluators), ReferenceSkeleton())
    held = collect(config)

    print(
        f"checkpoint {args.checkpoint or 'shipped demo'}; {len(held.walks)} walks, {len(held.dances_a)} dances; "
        "measures in cm, coefficient ± standard error\n"
    )
    print("| motion | measure | source | " + " | ".join(TERMS) + " |")
    print("|---|---|---|" + "---:|" * len(TERMS))
    for motion, samples in (("walks", held.walks), ("dances", held.dances_a)):
        sources: dict[str, list[MotionClip]] = {"real": [s.clip for s in samples]}
        if not args.real_only:
            sources["generated"] = [generate_for(model, s, [s.clip.shape], config, seed=s.index)[0] for s in samples]
        for source, clips in sources.items():
            measures = [hip_excursion(reader.joints(clip), walking=motion == "walks") for clip in clips]
            for name in TABLE5_MEASURES:
                coefficients, errors = _fit(100.0 * np.array([m[name] for m in measures]), samples)
                cells = " | ".join(f"{c:+.2f} ± {e:.2f}" for c, e in zip(coefficients, errors, strict=True))
                print(f"| {motion} | {name} | {source} | {cells} |")


if __name__ == "__main__":
    main()
