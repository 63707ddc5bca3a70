"""Whether a checkpoint's dances stay in range: for each held-out dance of the evaluation (set A), the
largest root distance from the origin and the largest joint rotation of the three shape rows (true,
canonical, placeholder), from the same call and seed as `odoriko evaluate`.

A dance FID of 10¹³ can mean a sample that flew apart or a metric that divided by a near-zero std
(docs/metrics.md); this tells the two apart from the SMPL parameters themselves.

    python benchmarks/probes/dance_extent.py --checkpoint runs/candidate --quick
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from odoriko_core.evaluation.demo_protocol import generate_for
from odoriko_core.evaluation.results.heldout import ResultsConfig, collect
from odoriko_core.evaluation.results.reader import SHAPE_ROWS, ablation_shapes
from odoriko_core.pipeline import Odoriko


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", default=None, help="default: the shipped demo checkpoint")
    parser.add_argument("--quick", action="store_true", help="the quick protocol's 24 dances (default: 48)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    model = Odoriko.from_pretrained(args.checkpoint)
    config = ResultsConfig.quick() if args.quick else ResultsConfig()
    print("| dance | frames | " + " | ".join(f"{row}: root m, rotation rad" for row in SHAPE_ROWS) + " |")
    print("|---|---:|" + "---:|" * len(SHAPE_ROWS))
    largest = np.zeros(2)
    for sample in collect(config).dances_a:
        music = model.encode_music(sample.music_path, offset_s=sample.music_offset_s)
        clips = generate_for(model, sample, ablation_shapes(sample), config, seed=sample.index, music=music)
        extents = [
            (float(np.linalg.norm(clip.transl, axis=-1).max()), float(np.linalg.norm(clip.body_pose, axis=-1).max()))
            for clip in clips
        ]
        largest = np.maximum(largest, np.max(extents, axis=0))
        cells = " | ".join(f"{root:.2f}, {rotation:.2f}" for root, rotation in extents)
        print(f"| {sample.index} | {sample.clip.num_frames} | {cells} |", flush=True)
    print(f"\nlargest over every dance and row: root {largest[0]:.2f} m from the origin, ", end="")
    print(f"joint rotation {largest[1]:.2f} rad")


if __name__ == "__main__":
    main()
