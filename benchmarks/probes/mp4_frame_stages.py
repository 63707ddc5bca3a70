"""Where an MP4 frame's time goes, stage by stage, on one thread: the floor with its shadows, the faces'
shading, the projection, the rasteriser and the labels, for three bodies at 640 × 480 (random poses of
the bundled body; the clip's skinning is done once before and not counted). Run it at an earlier commit
to time that commit's rasteriser.

    OMP_WAIT_POLICY=PASSIVE python -m benchmarks.probes.mp4_frame_stages
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from odoriko_core.body import BodyModel, Shape
from odoriko_core.export import video
from odoriko_core.export.placement import side_by_side
from odoriko_core.export.raster import Camera, Floor, rasterize, shade_faces
from odoriko_core.motion import MotionClip, clip_vertices


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=40)
    args = parser.parse_args()
    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    genders = ("female", "male", "female")
    bodies = [BodyModel.load(gender) for gender in genders]
    clips = [
        MotionClip(
            global_orient=rng.normal(size=(args.frames, 3)) * 0.1,
            body_pose=rng.normal(size=(args.frames, 21, 3)) * 0.2,
            transl=np.tile([0.0, 0.0, 0.9], (args.frames, 1)),
            shape=Shape(gender),
        )
        for gender in genders
    ]
    vertices = [
        clip_vertices(c, b).numpy() + offset for c, b, offset in zip(clips, bodies, side_by_side(3), strict=True)
    ]
    camera = Camera.framing(np.concatenate([v[::2].reshape(-1, 3) for v in vertices]), width=640, height=480)
    floor = Floor.seen_by(camera)
    colour = np.array([0.5, 0.5, 0.8])
    rasterize(
        floor.colour.copy(), floor.depth.copy(), camera.project(vertices[0][0]), bodies[0].faces[:1], colour[None]
    )
    spent = dict.fromkeys(("floor and shadows", "shading", "projection", "rasteriser", "labels"), 0.0)
    for frame in range(args.frames):
        posed = [v[frame] for v in vertices]
        start = time.perf_counter()
        image = floor.with_shadows(np.array([p[:, :2].mean(0) for p in posed]))
        depth = floor.depth.copy()
        spent["floor and shadows"] += time.perf_counter() - start
        for points, body in zip(posed, bodies, strict=True):
            start = time.perf_counter()
            faces, colours = shade_faces(points, body.faces, colour, camera)
            spent["shading"] += time.perf_counter() - start
            start = time.perf_counter()
            projected = camera.project(points)
            spent["projection"] += time.perf_counter() - start
            start = time.perf_counter()
            rasterize(image, depth, projected, faces, colours)
            spent["rasteriser"] += time.perf_counter() - start
        start = time.perf_counter()
        pixels = (np.clip(image, 0.0, 1.0) * 255).astype(np.uint8)
        video._draw_labels(pixels, ["1", "2", "3"], np.array([[160, 100], [320, 100], [480, 100]]), font_size=13)
        spent["labels"] += time.perf_counter() - start
    print(f"three bodies, 640 × 480, one thread, mean of {args.frames} frames (the first rasterised one is warm-up)")
    print("| stage | ms a frame |\n|---|---:|")
    for stage, seconds in spent.items():
        print(f"| {stage} | {seconds / args.frames * 1e3:.1f} |")
    print(f"| total | {sum(spent.values()) / args.frames * 1e3:.1f} |")


if __name__ == "__main__":
    main()
