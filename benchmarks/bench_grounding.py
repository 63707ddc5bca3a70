"""Grounding a clip: the full mesh's lowest vertex against `BodyModel.lowest_height`, in the same run.

`ground` used to skin all 7,908 vertices of every frame in float64 to find one number; it now ranks the
frames on the support vertices and computes every vertex's height only at the lowest few, in float32. For corpus
clips of 196 frames with random β, this prints both times and the largest difference in height.

    OMP_WAIT_POLICY=PASSIVE python benchmarks/bench_grounding.py --clips 8
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from odoriko_core.body import BodyModel, Shape
from odoriko_core.data.corpus import generate_clip
from odoriko_core.motion import clip_vertices


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clips", type=int, default=8)
    args = parser.parse_args()
    body = BodyModel.load("female")
    rng = np.random.default_rng(0)
    full_s, fast_s, differences = [], [], []
    index = 0
    while len(full_s) < args.clips:
        clip = generate_clip(index, seed=0).clip
        index += 1
        if clip.num_frames < 150:
            continue
        clip = clip.with_shape(Shape("female", rng.uniform(-2, 2, 10)))
        started = time.perf_counter()
        full = float(clip_vertices(clip, body)[..., 2].min())
        full_s.append(time.perf_counter() - started)
        started = time.perf_counter()
        fast = body.lowest_height(
            global_orient=clip.global_orient,
            body_pose=clip.body_pose,
            betas=np.tile(clip.shape.betas_array(), (clip.num_frames, 1)),
            transl=clip.transl,
        )
        fast_s.append(time.perf_counter() - started)
        differences.append(abs(fast - full))
    print(
        f"{args.clips} corpus clips of 150-196 frames, {len(body.support_vertex_ids)} support vertices of "
        f"{body.num_vertices}\n"
    )
    print("| method | median (s) | max (s) |\n|---|---:|---:|")
    print(f"| full mesh, float64 (before) | {statistics.median(full_s):.3f} | {max(full_s):.3f} |")
    print(f"| lowest_height (after) | {statistics.median(fast_s):.3f} | {max(fast_s):.3f} |")
    print(
        f"\nspeed-up ×{statistics.median(full_s) / statistics.median(fast_s):.1f}; "
        f"largest height difference {1000 * max(differences):.4f} mm"
    )


if __name__ == "__main__":
    main()
