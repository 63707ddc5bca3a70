"""How the cleanup's foot locking moves estimated legs: root-relative MPJPE (22 joints) of the estimate on
held-out corpus clips, raw, grounded only, and cleaned at two contact-speed limits.

    python benchmarks/probes/estimation_cleanup.py --clips 16
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from odoriko_core.body import BodyModel
from odoriko_core.data.corpus import generate_clip
from odoriko_core.evaluation.estimation import mpjpe
from odoriko_core.motion import MotionClip, clip_joints
from odoriko_core.motion.cleanup import clean_contacts, lifted, support_offsets
from odoriko_core.motion.contacts import CONTACT_SPEED, foot_contacts
from odoriko_core.pipeline import ESTIMATION_CONTACT_SPEED, Odoriko


def _relative(clip: MotionClip, body: BodyModel) -> np.ndarray:
    joints = clip_joints(clip, body).numpy()[:, :22]
    return joints - joints[:, :1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--clips", type=int, default=16)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    model = Odoriko.from_pretrained()
    errors: dict[str, list[float]] = {}
    index, done = 100_000, 0  # the results protocol's held-out draw starts here
    while done < args.clips:
        sample = generate_clip(index, seed=0)
        index += 1
        if sample.split != "heldout":
            continue
        done += 1
        result = model.estimate(keypoints=sample.keypoints_2d, seed=sample.index, raw=True)
        frames = min(sample.clip.num_frames, result.clip.num_frames)
        truth, clip = sample.clip.slice(0, frames), result.clip.with_shape(sample.clip.shape).slice(0, frames)
        body = model.body(truth.shape.gender)

        target = _relative(truth, body)
        variants = {
            "raw": clip,
            "grounded only": lifted(clip, support_offsets(foot_contacts(clip, body))),
            f"cleaned, contacts < {100 * CONTACT_SPEED:g} cm/frame (generate)": clean_contacts(clip, body),
            f"cleaned, contacts < {100 * ESTIMATION_CONTACT_SPEED:g} cm/frame (estimate)": clean_contacts(
                clip, body, contact_speed=ESTIMATION_CONTACT_SPEED
            ),
        }
        for name, variant in variants.items():
            errors.setdefault(name, []).append(1000 * mpjpe(_relative(variant, body), target))
    for name, values in errors.items():
        print(f"{name:48s} MPJPE {np.mean(values):6.2f} mm ({len(values)} clips)")


if __name__ == "__main__":
    main()
