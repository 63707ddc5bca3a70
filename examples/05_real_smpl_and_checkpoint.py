"""Load real SMPL files and a checkpoint of your own, and generate with them.

SMPL's licence keeps its files out of this repository: download SMPL_FEMALE / SMPL_MALE / SMPL_NEUTRAL
(.pkl or .npz) and pass their folder. Without `--smpl-dir` the bundled body stands in, which is what
the test of this example runs on. A checkpoint is any folder `odoriko train` wrote (its `checkpoint/`).

    python examples/05_real_smpl_and_checkpoint.py --smpl-dir ~/smpl --checkpoint runs/k4/checkpoint
"""

from __future__ import annotations

import argparse
from pathlib import Path

from odoriko_core.body import BodyModel, Shape
from odoriko_core.pipeline import Odoriko


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--smpl-dir", type=Path, default=None, help="folder with SMPL_{FEMALE,MALE,NEUTRAL} files")
    parser.add_argument("--checkpoint", type=Path, default=None, help="default: the shipped demo checkpoint")
    parser.add_argument("--steps", type=int, default=25)
    args = parser.parse_args()

    body = BodyModel.load("female", smpl_dir=args.smpl_dir)
    print(f"body {body.body_model_id}: {body.num_vertices} vertices, {len(body.faces)} faces")
    model = Odoriko.from_pretrained(args.checkpoint, smpl_dir=args.smpl_dir)
    print(f"checkpoint: {args.checkpoint or 'shipped demo'}; its β belong to {model.checkpoint.body_model_id}")
    clip = model.generate(
        text="a person sits down and stands up",
        shapes=[Shape("male", [1.0] + [0.0] * 9)],
        num_frames=80,
        steps=args.steps,
    )[0]
    print(f"generated {clip.num_frames} frames; metadata {clip.metadata}")


if __name__ == "__main__":
    main()
