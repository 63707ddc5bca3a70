"""Why do generated dances reverse the corpus's female/male direction of HEA, HSA and MCD while walks keep
it? Table 5 compares gender means, which mix the gender's style with the body's size (male bodies are
larger on average). This probe separates the two: per clip, each measure is fitted by least squares as
a + b·female + c·β0 + d·β1 (β0 the overall size, β1 the girth), for the real and the generated clips of
the protocol's held-out walks and dances (true shape, the protocol's first-repeat noise, so the means
are Table 5's). If the generated dances' gender term has the real one's sign but their size term is
far larger, the reversal is size leaking into the dance, not a lost gender style.

    python -m benchmarks.probes.dance_shape_effects --checkpoint assets/checkpoints/demo
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from odoriko_core.evaluation.demo_protocol import generate_for
from odoriko_core.evaluation.evaluators import EvaluatorSet
from odoriko_core.evaluation.features import ReferenceSkeleton
from odoriko_core.evaluation.kinematics import hip_excursion
from odoriko_core.evaluation.results import ResultsConfig
from odoriko_core.evaluation.results.heldout import Condition, collect
from odoriko_core.evaluation.results.music import TABLE5_MEASURES
from odoriko_core.evaluation.results.reader import Reader
from odoriko_core.motion import MotionClip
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
    args = parser.parse_args()
    config = ResultsConfig(captions=0, estimations=0)
    model = Odoriko.from_pretrained(args.checkpoint)
    reader = Reader(model, EvaluatorSet.load(args.evaluators), ReferenceSkeleton())
    held = collect(config)

    print(f"checkpoint {args.checkpoint or 'shipped demo'}; measures in cm, coefficient ± standard error\n")
    print("| motion | measure | source | " + " | ".join(TERMS) + " |")
    print("|---|---|---|" + "---:|" * len(TERMS))
    for motion, samples in (("walks", held.walks), ("dances", held.dances_a)):
        generated: list[MotionClip] = [generate_for(model, s, [s.clip.shape], config, seed=s.index)[0] for s in samples]
        for source, clips in (("real", [s.clip for s in samples]), ("generated", generated)):
            measures = [hip_excursion(reader.joints(clip), walking=motion == "walks") for clip in clips]
            for name in TABLE5_MEASURES:
                coefficients, errors = _fit(100.0 * np.array([m[name] for m in measures]), samples)
                cells = " | ".join(f"{c:+.2f} ± {e:.2f}" for c, e in zip(coefficients, errors, strict=True))
                print(f"| {motion} | {name} | {source} | {cells} |")


if __name__ == "__main__":
    main()
