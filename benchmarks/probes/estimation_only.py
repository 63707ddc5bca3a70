"""The evaluation's estimation section alone, for reading an estimator run in minutes instead of the whole
protocol: gender accuracy, β MAE and the MPJPE table of `odoriko evaluate`, on as many held-out clips as
asked (the quick protocol uses 24, the full one 48). `--seed 1` reads the validation clips, which pick
between candidates; the reported protocol's (seed 0) then confirms the pick.

    python benchmarks/probes/estimation_only.py runs/candidate --estimations 96 --seed 1
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import torch

from odoriko_core.evaluation.evaluators import EvaluatorSet
from odoriko_core.evaluation.features import ReferenceSkeleton
from odoriko_core.evaluation.results.heldout import ResultsConfig, collect
from odoriko_core.evaluation.results.keypoints import estimation_table
from odoriko_core.evaluation.results.reader import Reader
from odoriko_core.pipeline import Odoriko


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", type=Path)
    parser.add_argument("--estimations", type=int, default=48, help="held-out clips")
    parser.add_argument("--seed", type=int, default=0, help="corpus seed of the held-out clips (1: validation)")
    parser.add_argument("--evaluators", type=Path, default=Path("assets/evaluators"))
    args = parser.parse_args()
    torch.set_num_threads(1)
    config = dataclasses.replace(ResultsConfig(), estimations=args.estimations, corpus_seed=args.seed)
    reader = Reader(Odoriko.from_pretrained(args.checkpoint), EvaluatorSet.load(args.evaluators), ReferenceSkeleton())
    lines, document, *_ = estimation_table(reader, collect(config), config)
    print("\n".join(lines))
    print(f"\ngender accuracy {document['gender_accuracy']:.3f}, β MAE {document['beta_mae']:.3f}")


if __name__ == "__main__":
    main()
