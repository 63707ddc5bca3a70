"""Estimate a body and its motion from 2D keypoints, then drive that estimated body with a prompt.

The keypoints are a held-out clip of the bundled corpus, projected through its random camera with
detector noise, so the true shape is known and printed beside the estimate. Any OpenPose-18 array
(frames × 18 × 3 pixels) works the same way.

    python examples/04_estimate_then_drive.py
"""

from __future__ import annotations

import argparse

import numpy as np

from odoriko_core.data.corpus import generate_clip
from odoriko_core.pipeline import Odoriko


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clip", type=int, default=7, help="corpus clip index (held-out ones are preferred)")
    parser.add_argument("--prompt", default="a person jumps in place twice")
    parser.add_argument("--steps", type=int, default=25)
    args = parser.parse_args()

    index = next(i for i in range(args.clip, args.clip + 200) if generate_clip(i, seed=0).split == "heldout")
    sample = generate_clip(index, seed=0)
    model = Odoriko.from_pretrained()
    result = model.estimate(keypoints=sample.keypoints_2d, steps=args.steps)
    truth = sample.clip.shape
    print(f"clip {index}: {sample.clip.num_frames} frames of {', '.join(sample.families)}")
    print(f"true shape:      {truth.summary()}")
    print(f"estimated shape: {result.shape.summary()} (p male {result.male_probability:.2f})")
    driven = model.generate(text=args.prompt, shapes=[result.shape], num_frames=100, steps=args.steps)[0]
    print(
        f"'{args.prompt}' on the estimated body: {driven.num_frames} frames, "
        f"pelvis height range {np.ptp(driven.transl[:, 2]):.2f} m"
    )


if __name__ == "__main__":
    main()
