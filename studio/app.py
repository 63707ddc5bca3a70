"""The studio's entry point: parse flags, start the viser server on loopback, serve until interrupted."""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence

import numpy as np
import viser

from odoriko_core.body import BodyModel
from odoriko_core.motion import MotionClip, ground
from odoriko_core.rotations import SMPL_REST_TO_WORLD, matrix_to_axis_angle


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description="Odoriko Studio: shape-aware motion in the browser.")
    parser.add_argument("--smpl-dir", default=None, help="folder with real SMPL files (default: the bundled body)")
    parser.add_argument("--host", default="127.0.0.1", help="interface to bind (default: loopback only)")
    parser.add_argument("--port", type=int, default=8080, help="port (default: 8080)")
    return parser


def standing_clip(body: BodyModel) -> MotionClip:
    """One frame of the body standing at the origin, feet on the floor."""
    import torch

    orient = matrix_to_axis_angle(torch.tensor(SMPL_REST_TO_WORLD, dtype=torch.float64)).numpy()[None]
    clip = MotionClip(global_orient=orient, body_pose=np.zeros((1, 21, 3)), transl=np.zeros((1, 3)))
    return ground(clip, body, over="first_frame")


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    body = BodyModel.load("neutral", smpl_dir=args.smpl_dir)
    clip = standing_clip(body)
    vertices = body.forward(global_orient=clip.global_orient, body_pose=clip.body_pose, transl=clip.transl).vertices[0]

    server = viser.ViserServer(host=args.host, port=args.port)
    server.scene.set_up_direction("+z")
    server.scene.add_grid("/ground", width=10.0, height=10.0, plane="xy")
    server.scene.add_mesh_simple("/body", vertices=vertices.numpy().astype(np.float32), faces=body.faces.astype(np.uint32),
                                 color=(180, 190, 210))
    print(f"Odoriko Studio at http://{args.host}:{args.port}", flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        server.stop()
    return 0
