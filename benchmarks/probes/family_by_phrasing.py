"""Is the generator's low action-family accuracy one of paraphrase or of fitting? Family accuracy of
motion generated from seen phrasings (single-action clips of the training corpus, their own training
captions) beside the protocol's held-out phrasings (held-out clips, held-out captions), per family, read
by the frozen family classifier. The real clips of both sets are read too, as the classifier's ceiling.

If seen phrasings score far higher, the text side does not generalise (captions, text encoder); if both
score alike, the generator does not fit the motions it was shown.

    python benchmarks/probes/family_by_phrasing.py --checkpoint assets/checkpoints/demo --clips 48
"""

from __future__ import annotations

import argparse
import collections
from pathlib import Path

import numpy as np

from odoriko_core.data.corpus.generate import generate_clip
from odoriko_core.evaluation.demo_protocol import generate_for
from odoriko_core.evaluation.evaluators import EvaluatorSet
from odoriko_core.evaluation.features import ReferenceSkeleton
from odoriko_core.evaluation.results.heldout import Condition, ResultsConfig, collect
from odoriko_core.evaluation.results.reader import Reader
from odoriko_core.pipeline import Odoriko


def _seen(count: int, *, corpus_size: int) -> list[Condition]:
    """The first `count` single-action text clips of the training split, indices inside the training corpus."""
    found = []
    for index in range(corpus_size):
        sample = generate_clip(index, seed=0)
        if sample.split == "train" and sample.task == "t2m" and len(sample.families) == 1:
            found.append(Condition.from_corpus(sample))
            if len(found) == count:
                return found
    raise ValueError(f"only {len(found)} single-action training clips below index {corpus_size}")


def _predicted(reader: Reader, clips: list) -> list[str]:
    probabilities = reader.evaluators.family_probabilities(reader.features(clips))
    return [reader.evaluators.config.families[i] for i in probabilities.argmax(-1)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", default=None, help="checkpoint folder (default: the shipped demo)")
    parser.add_argument("--evaluators", type=Path, default=Path("assets/evaluators"))
    parser.add_argument("--clips", type=int, default=48, help="single-action clips per set")
    parser.add_argument("--corpus-size", type=int, default=4000, help="clips of the training corpus")
    args = parser.parse_args()
    config = ResultsConfig()
    model = Odoriko.from_pretrained(args.checkpoint)
    reader = Reader(model, EvaluatorSet.load(args.evaluators), ReferenceSkeleton())
    held = [c for c in collect(config).text_a if c.families is not None and len(c.families) == 1][: args.clips]
    sets = {"seen phrasings (training clips)": _seen(len(held), corpus_size=args.corpus_size), "held-out": held}

    per_family: dict[str, dict[str, list[bool]]] = collections.defaultdict(lambda: collections.defaultdict(list))
    print(f"checkpoint {args.checkpoint or 'shipped demo'}; guidance {config.guidance}, {config.steps} steps\n")
    print("| set | clips | real clips, accuracy | generated, accuracy | most common confusion |")
    print("|---|---:|---:|---:|---|")
    for name, conditions in sets.items():
        truth = [c.families[0] for c in conditions]
        real = _predicted(reader, [c.clip for c in conditions])
        generated = _predicted(reader, [generate_for(model, c, [c.clip.shape], config)[0] for c in conditions])
        for family, guess in zip(truth, generated, strict=True):
            per_family[family][name].append(guess == family)
        confusions = collections.Counter((t, g) for t, g in zip(truth, generated, strict=True) if t != g)
        worst = ", ".join(f"{t} → {g} ({n})" for (t, g), n in confusions.most_common(3))
        print(
            f"| {name} | {len(conditions)} | {np.mean([r == t for r, t in zip(real, truth, strict=True)]):.3f} "
            f"| {np.mean([g == t for g, t in zip(generated, truth, strict=True)]):.3f} | {worst} |"
        )
    print("\n| family | " + " | ".join(sets) + " |\n|---|" + "---:|" * len(sets))
    for family in sorted(per_family):
        cells = []
        for name in sets:
            hits = per_family[family][name]
            cells.append(f"{sum(hits)} of {len(hits)}" if hits else "")
        print(f"| {family} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
