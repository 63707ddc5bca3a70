"""Seam pop of 14 s walks against the length of the seam's cross-fade (`pipeline.SEAM_BLEND`): two bodies
of different shape, ten seeds, the pop as `motion.physical.seam_pop` reads it (issue 39's bar: 2).

    python benchmarks/probes/seam_blend.py 20 40 80
"""

from __future__ import annotations

import argparse

import torch

import odoriko_core.pipeline as pipeline
from odoriko_core.body import Shape
from odoriko_core.motion.physical import physical_measures

BODIES = (Shape("female", betas=(-1.5,) + (0.0,) * 9), Shape("male", betas=(2.0, 1.0) + (0.0,) * 8))
FRAMES = 280


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("blends", nargs="+", type=int, help="cross-fade lengths (frames) to try")
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    model = pipeline.Odoriko.from_pretrained()
    seams = pipeline.window_seams(FRAMES)
    for blend in args.blends:
        pipeline.SEAM_BLEND = blend  # read by generate at each call
        pops = []
        for seed in range(args.seeds):
            clips = model.generate(text="a person walks forward", shapes=list(BODIES), num_frames=FRAMES, seed=seed)
            pops += [physical_measures(c, model.body(c.shape.gender), seams=seams).seam_pop or 0.0 for c in clips]
        print(
            f"blend {blend:3d}: {sum(p <= 2 for p in pops)} of {len(pops)} within 2x, max {max(pops):.2f}; "
            + " ".join(f"{p:.2f}" for p in pops)
        )


if __name__ == "__main__":
    main()
