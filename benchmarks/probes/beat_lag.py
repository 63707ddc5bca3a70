"""Phase of generated dances against the music: beat hit rate (±1 frame) with the motion beats shifted by
each lag, for the checkpoint's dances and for the corpus dances of the same held-out conditions.

A model that follows the beat peaks at lag 0, as the corpus does; one that dances in time but out of
phase peaks elsewhere (a motion beat at frame b hits the music beat at b + lag). `--shift K` plays the
music K frames early (motion frame f hears music frame f + K): if the generated peak moves by K, the
phase comes from the music and not from somewhere else. `--guidance` sets the classifier-free scale.

A second table folds the mean joint speed over the beat: eight bins of the beat phase (0 = on the
beat), each relative to the clip's mean speed. The corpus slows into the beat and moves between beats.

    python benchmarks/probes/beat_lag.py --dances 12 [--shift 3] [--guidance 1]
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np
import torch

from odoriko_core.conditions.music import beat_phase
from odoriko_core.diffusion.guidance import GENERATION_GUIDANCE_SCALE
from odoriko_core.evaluation.demo_protocol import ProtocolConfig, collect
from odoriko_core.motion import clip_joints
from odoriko_core.motion.beats import beat_hit_rate, kinematic_beats, mean_joint_speed
from odoriko_core.motion.biomechanics import mean_joint_acceleration
from odoriko_core.pipeline import Odoriko

LAGS = range(-6, 7)
PHASE_BINS = 8


def speed_over_the_beat(joints: np.ndarray, beat_times_s: np.ndarray) -> np.ndarray:
    """Mean joint speed in each beat-phase bin, over the clip's mean speed (PHASE_BINS,)."""
    speed = mean_joint_speed(joints)
    # Speed between frames t and t + 1 belongs to the phase at t + 1/2.
    phase = beat_phase(len(joints), beat_times_s)
    bins = np.floor(((phase[:-1] + phase[1:]) / 2 % 1.0) * PHASE_BINS).astype(int)
    profile = np.array([speed[bins == b].mean() if np.any(bins == b) else np.nan for b in range(PHASE_BINS)])
    return profile / speed.mean()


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
    sources = ("generated", "corpus")
    hits = {name: np.zeros(len(LAGS)) for name in sources}
    jitter: dict[str, list[float]] = {name: [] for name in sources}
    profiles: dict[str, list[np.ndarray]] = {name: [] for name in sources}
    for sample in dances:
        music = model.encode_music(sample.music_path, offset_s=sample.music_offset_s)
        beat_times_s = music.extras["beat_times_s"]
        heard = torch.clamp(torch.arange(music.length) + args.shift, 0, music.length - 1)
        music = dataclasses.replace(music, tokens=music.tokens[heard], extras={})
        (clip,) = model.generate(
            music=music,
            shapes=[sample.clip.shape],
            num_frames=sample.clip.num_frames,
            seed=sample.index,
            guidance=args.guidance,
        )
        for name, motion in zip(sources, (clip, sample.clip), strict=True):
            joints = clip_joints(motion, model.body(motion.shape.gender)).numpy()[:, :22]
            profiles[name].append(speed_over_the_beat(joints, beat_times_s))
            beats = kinematic_beats(joints)
            hits[name] += [beat_hit_rate(beats + lag, sample.beat_frames, tolerance=1) for lag in LAGS]
            jitter[name].append(100 * mean_joint_acceleration(joints))
    periods = [float(np.median(np.diff(sample.beat_frames))) for sample in dances]
    print(
        f"{len(dances)} held-out dances, music beat period {np.median(periods):.0f} frames (median); "
        f"music shifted {args.shift} frames early, guidance {args.guidance:g}"
    )
    print("| lag (frames) | " + " | ".join(str(lag) for lag in LAGS) + " |")
    print("|---|" + "---:|" * len(LAGS))
    for name, totals in hits.items():
        print(f"| {name} | " + " | ".join(f"{value / len(dances):.2f}" for value in totals) + " |")
    print(
        f"mean joint acceleration (cm/frame², a jitter measure): generated {np.mean(jitter['generated']):.2f}, "
        f"corpus {np.mean(jitter['corpus']):.2f}"
    )
    print("\nmean joint speed over the beat (phase bins, relative to each clip's mean speed)")
    print("| beat phase | " + " | ".join(f"{b}/{PHASE_BINS}" for b in range(PHASE_BINS)) + " |")
    print("|---|" + "---:|" * PHASE_BINS)
    for name, rows in profiles.items():
        print(f"| {name} | " + " | ".join(f"{value:.2f}" for value in np.nanmean(rows, axis=0)) + " |")


if __name__ == "__main__":
    main()
