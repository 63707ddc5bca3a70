"""Idle and clap prompts in their held-out phrasings: does the model stand still, and do the hands meet?

Every held-out idle phrasing (docs/corpus.md; the generator never trained on them) under both held-out
subject frames, for two bodies of different shape over several seeds: the pelvis's vertical range and
its travel, against issue 38's bar (range ≤ 0.08 m and travel ≤ 0.3 m in ≥ 95 % of clips). Then the
held-out clap phrasings: the closest the wrists come (≤ 0.08 m is a clap).

    python benchmarks/idle_and_claps.py --checkpoint runs/candidate --seeds 3
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from odoriko_core.body import Shape
from odoriko_core.data.corpus.captions import FRAMES, IDLE_PHRASES, PHRASES
from odoriko_core.motion import clip_joints
from odoriko_core.motion.biomechanics import pelvis_range, travel
from odoriko_core.pipeline import Odoriko
from odoriko_core.skeleton import SMPL_JOINT_NAMES

BODIES = (Shape("female", betas=(-1.5,) + (0.0,) * 9), Shape("male", betas=(2.0, 1.0) + (0.0,) * 8))
WRISTS = [SMPL_JOINT_NAMES.index(f"{side}_wrist") for side in ("left", "right")]
RANGE_BAR, TRAVEL_BAR, CLAP_BAR = 0.08, 0.3, 0.08


def prompts(phrases: list[str]) -> list[str]:
    return [frame.format(phrase) for phrase in phrases for frame in FRAMES["heldout"]]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", default=None)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=6.0)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    model = Odoriko.from_pretrained(args.checkpoint)
    frames = round(args.seconds * 20)

    def joints_of(prompt: str, seed: int) -> list[np.ndarray]:
        clips = model.generate(text=prompt, shapes=list(BODIES), num_frames=frames, seed=seed)
        return [clip_joints(c, model.body(c.shape.gender)).numpy() for c in clips]

    idle = prompts([p for pool in IDLE_PHRASES.values() for p in pool["heldout"]])
    ranges, travels = [], []
    print(f"{'idle prompt':48s} {'pelvis range (m)':>24s} {'travel (m)':>20s}")
    for prompt in idle:
        measured = [joints_of(prompt, seed) for seed in range(args.seeds)]
        r = [pelvis_range(j) for clips in measured for j in clips]
        t = [travel(j) for clips in measured for j in clips]
        ranges += r
        travels += t
        print(f"{prompt:48s} {np.median(r):12.3f} (max {max(r):.3f}) {np.median(t):10.3f} (max {max(t):.3f})")
    still = np.mean((np.array(ranges) <= RANGE_BAR) & (np.array(travels) <= TRAVEL_BAR))
    print(f"\n{len(ranges)} idle clips: {100 * still:.0f} % within range ≤ {RANGE_BAR} m and travel ≤ {TRAVEL_BAR} m")

    claps = prompts([p.format(count="three times") for p in PHRASES["clap"]["heldout"]])
    closest = []
    for prompt in claps:
        for seed in range(args.seeds):
            for joints in joints_of(prompt, seed):
                closest.append(float(np.linalg.norm(joints[:, WRISTS[0]] - joints[:, WRISTS[1]], axis=-1).min()))
    closest_array = np.array(closest)
    print(
        f"{len(closest)} clap clips: closest wrists median {np.median(closest_array):.3f} m, "
        f"{100 * np.mean(closest_array <= CLAP_BAR):.0f} % within {CLAP_BAR} m"
    )


if __name__ == "__main__":
    main()
