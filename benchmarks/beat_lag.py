"""Phase of generated dances against the music: beat hit rate (±1 frame) with the motion beats shifted by
each lag, for the checkpoint's dances and for the corpus dances of the same held-out conditions.

A model that follows the beat peaks at lag 0, as the corpus does; one that dances in time but out of
phase peaks elsewhere (a motion beat at frame b hits the music beat at b + lag).

    python benchmarks/beat_lag.py --dances 12
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from odoriko_core.evaluation.beats import beat_hit_rate, kinematic_beats
from odoriko_core.evaluation.demo_protocol import ProtocolConfig, collect
from odoriko_core.motion import clip_joints
from odoriko_core.pipeline import Odoriko

LAGS = range(-6, 7)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", default=None, help="default: the shipped demo checkpoint")
    parser.add_argument("--dances", type=int, default=12)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    model = Odoriko.from_pretrained(args.checkpoint)
    dances = collect(ProtocolConfig(walks=0, jumps=0, dances=args.dances, estimations=0)).dances
    generated, corpus = np.zeros(len(LAGS)), np.zeros(len(LAGS))
    for sample in dances:
        music = model.encode_music(sample.music_path, offset_s=sample.music_offset_s)
        (clip,) = model.generate(
            music=music, shapes=[sample.clip.shape], num_frames=sample.clip.num_frames, seed=sample.index
        )
        for totals, motion in ((generated, clip), (corpus, sample.clip)):
            beats = kinematic_beats(clip_joints(motion, model.body(motion.shape.gender)).numpy()[:, :22])
            totals += [beat_hit_rate(beats + lag, sample.beat_frames, tolerance=1) for lag in LAGS]
    periods = [float(np.median(np.diff(sample.beat_frames))) for sample in dances]
    print(f"{len(dances)} held-out dances, music beat period {np.median(periods):.0f} frames (median)")
    print("| lag (frames) | " + " | ".join(str(lag) for lag in LAGS) + " |")
    print("|---|" + "---:|" * len(LAGS))
    for name, totals in (("generated", generated), ("corpus", corpus)):
        print(f"| {name} | " + " | ".join(f"{value / len(dances):.2f}" for value in totals) + " |")


if __name__ == "__main__":
    main()
