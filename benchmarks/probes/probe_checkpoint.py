"""A quick look at a training checkpoint on probe conditions that `odoriko evaluate` does not use.

Choosing a checkpoint on the evaluation's own dances would tune on them, so the probes come from
corpus indices from 200,000 on (the evaluation's start at 100,000). It prints:

- the evaluation's beat check, as `odoriko evaluate` prints it (real against shuffled music, filtered and
  raw output, the per-dance gap with its standard error);
- walks: how fast the generated walks travel against their corpus clips, and how many barely move
  (under 0.15 m/s), since walks with held-out verbs that stand still drag down every gait statistic;
- with `--estimations N`, how hard motion estimated from the clips' projected keypoints shakes, raw and
  with the pipeline's filter, against the corpus clips (mean joint acceleration).

    python benchmarks/probes/probe_checkpoint.py --checkpoint runs/demo10/checkpoint --dances 24 --walks 24
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from odoriko_core.evaluation.demo_protocol import Conditions, ProtocolConfig, _joints, beats, collect, generate_for
from odoriko_core.motion import MOTION_FPS, MotionClip
from odoriko_core.motion.biomechanics import mean_joint_acceleration
from odoriko_core.pipeline import ESTIMATION_SMOOTHING, Odoriko

STANDING_STILL_M_S = 0.15


def travel_speed(model: Odoriko, clip: MotionClip) -> float:
    """Pelvis displacement from the first to the last frame over the clip's duration (m/s)."""
    pelvis = _joints(model, clip)[:, 0]
    return float(np.linalg.norm(pelvis[-1, :2] - pelvis[0, :2]) * MOTION_FPS / (len(pelvis) - 1))


def jitter(model: Odoriko, clip: MotionClip) -> float:
    """Mean joint acceleration (cm/frame²)."""
    return 100 * mean_joint_acceleration(_joints(model, clip))


def walks(model: Odoriko, conditions: Conditions, config: ProtocolConfig) -> str:
    corpus = np.array([travel_speed(model, sample.clip) for sample in conditions.walks])
    generated = np.array(
        [
            travel_speed(model, generate_for(model, sample, [sample.clip.shape], config)[0])
            for sample in conditions.walks
        ]
    )
    return (
        f"{len(corpus)} walks, their first held-out caption: generated {generated.mean():.2f} m/s against the "
        f"corpus's {corpus.mean():.2f}; {int((generated < STANDING_STILL_M_S).sum())} of {len(corpus)} under "
        f"{STANDING_STILL_M_S} m/s."
    )


def estimation_jitter(model: Odoriko, conditions: Conditions) -> str:
    rows = [
        [jitter(model, sample.clip)]
        + [
            jitter(model, model.estimate(keypoints=sample.keypoints_2d, seed=sample.index, smoothing=sigma).clip)
            for sigma in (0.0, ESTIMATION_SMOOTHING)
        ]
        for sample in conditions.any
    ]
    corpus, raw, filtered = np.mean(rows, axis=0)
    return (
        f"{len(rows)} clips estimated from their projected keypoints, jitter (cm/frame²): corpus {corpus:.2f}, "
        f"raw {raw:.2f}, filtered (σ = {ESTIMATION_SMOOTHING:g}) {filtered:.2f}."
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", default=None, help="default: the shipped demo checkpoint")
    parser.add_argument("--dances", type=int, default=24)
    parser.add_argument("--walks", type=int, default=24)
    parser.add_argument("--estimations", type=int, default=0)
    parser.add_argument("--first-index", type=int, default=200_000, help="first corpus index of the probes")
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    model = Odoriko.from_pretrained(args.checkpoint)
    config = ProtocolConfig(
        dances=args.dances, walks=args.walks, jumps=0, estimations=args.estimations, first_index=args.first_index
    )
    conditions = collect(config)
    print(f"checkpoint: {args.checkpoint or 'shipped'}")
    if conditions.dances:
        print("\n" + "\n".join(beats(model, conditions, config)))
    if conditions.walks:
        print("\n" + walks(model, conditions, config))
    if conditions.any:
        print("\n" + estimation_jitter(model, conditions))


if __name__ == "__main__":
    main()
