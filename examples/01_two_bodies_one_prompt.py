"""Two bodies under one prompt, from the same noise, exported as one GLB and one npz each.

python examples/01_two_bodies_one_prompt.py --out runs/examples
"""

from __future__ import annotations

import argparse
from pathlib import Path

from odoriko_core.body import Shape
from odoriko_core.export import export_clips
from odoriko_core.pipeline import Odoriko


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--prompt", default="a person walks forward and waves")
    parser.add_argument("--seconds", type=float, default=4.0)
    parser.add_argument("--steps", type=int, default=25)
    parser.add_argument("--out", type=Path, default=Path("runs/examples"))
    args = parser.parse_args()

    model = Odoriko.from_pretrained()  # the shipped demo checkpoint and the bundled body
    shapes = [Shape("female", [-1.5] + [0.0] * 9), Shape("male", [2.0] + [0.0] * 9)]
    clips = model.generate(text=args.prompt, shapes=shapes, num_frames=round(args.seconds * 20), steps=args.steps)
    for clip in clips:
        print(
            f"{clip.shape.gender}, β0 = {clip.shape.betas[0]:+.1f}: {clip.num_frames} frames, "
            f"pelvis travels {abs(clip.transl[-1, :2] - clip.transl[0, :2]).sum():.2f} m (L1)"
        )
    folder = args.out / "01"
    for path in export_clips(clips, format="glb", path=f"{folder}/", overwrite=True):  # one file, both bodies
        print("wrote", path)
    for path in export_clips(clips, format="npz", path=f"{folder}/", overwrite=True):  # one file per body
        print("wrote", path)


if __name__ == "__main__":
    main()
