"""Phase of generated dances against the music: beat hit rate (±1 frame) with the motion beats shifted by
each lag, for the checkpoint's dances and for the corpus dances of the same held-out conditions.

A model that follows the beat peaks at lag 0, as the corpus does; one that dances in time but out of
phase peaks elsewhere (a motion beat at frame b hits the music beat at b + lag). `--shift K` plays the
music K frames early (motion frame f hears music frame f + K): if the generated peak moves by K, the
phase comes from the music and not from somewhere else. `--guidance` sets the classifier-free scale.

    python benchmarks/beat_lag.py --dances 12 [--shift 3] [--guidance 1]
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np
import torch

from odoriko_core.diffusion.guidance import GENERATION_GUIDANCE_SCALE
from odoriko_core.evaluation.beats import beat_hit_rate, kinematic_beats
from odoriko_core.evaluation.demo_protocol import ProtocolConfig, collect
from odoriko_core.evaluation.kinematics import mean_joint_acceleration
from odoriko_core.motion import clip_joints
from odoriko_core.pipeline import Odoriko

LAGS = range(-6, 7)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", default=None, help="default: the shipped demo checkpoint")
    parser.add_argument("--dances", type=int, default=12)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--shift", type=int, default=0, help="play the music this many frames early")
    parser.add_argument("--guidance", type=float, default=GENERATION_GUIDANCE_SCALE)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    model = Odoriko.from_pretrained(args.checkpoint)
    dances = collect(ProtocolConfig(walks=0, jumps=0, dances=args.dances, estimations=0)).dances
    generated, corpus = np.zeros(len(LAGS)), np.zeros(len(LAGS))
    generated_jerk: list[float] = []
    corpus_jerk: list[float] = []
    for sample in dances:
        music = model.encode_music(sample.music_path, offset_s=sample.music_offset_s)
        heard = torch.clamp(torch.arange(music.length) + args.shift, 0, music.length - 1)
        music = dataclasses.replace(music, tokens=music.tokens[heard], extras={})
        (clip,) = model.generate(
            music=music,
            shapes=[sample.clip.shape],
            num_frames=sample.clip.num_frames,
            seed=sample.index,
            guidance=args.guidance,
        )
        for totals, jerk, motion in ((generated, generated_jerk, clip), (corpus, corpus_jerk, sample.clip)):
            joints = clip_joints(motion, model.body(motion.shape.gender)).numpy()[:, :22]
            beats = kinematic_beats(joints)
            totals += [beat_hit_rate(beats + lag, sample.beat_frames, tolerance=1) for lag in LAGS]
            jerk.append(100 * mean_joint_acceleration(joints))
    periods = [float(np.median(np.diff(sample.beat_frames))) for sample in dances]
    print(
        f"{len(dances)} held-out dances, music beat period {np.median(periods):.0f} frames (median); "
        f"music shifted {args.shift} frames early, guidance {args.guidance:g}"
    )
    print("| lag (frames) | " + " | ".join(str(lag) for lag in LAGS) + " |")
    print("|---|" + "---:|" * len(LAGS))
    for name, totals in (("generated", generated), ("corpus", corpus)):
        print(f"| {name} | " + " | ".join(f"{value / len(dances):.2f}" for value in totals) + " |")
    print(
        f"mean joint acceleration (cm/frame², a jitter measure): generated {np.mean(generated_jerk):.2f}, "
        f"corpus {np.mean(corpus_jerk):.2f}"
    )


if __name__ == "__main__":
    main()
