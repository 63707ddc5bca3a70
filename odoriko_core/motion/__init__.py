"""Motion clips, the paper's 136-d representation, forward kinematics and normalisation."""

from odoriko_core.motion.clip import MAX_FPS, MAX_WINDOW_FRAMES, MIN_FPS, MOTION_FPS, MotionClip, check_fps
from odoriko_core.motion.kinematics import clip_joints, clip_vertices, ground, transform_ground_plane
from odoriko_core.motion.normalization import MotionStats
from odoriko_core.motion.representation import (
    ESTIMATION_MOTION_DIM,
    MOTION_DIM,
    RootStart,
    append_camera_root,
    canonicalize,
    decode,
    encode,
)
from odoriko_core.motion.resample import resample

__all__ = [
    "ESTIMATION_MOTION_DIM",
    "MAX_FPS",
    "MAX_WINDOW_FRAMES",
    "MIN_FPS",
    "MOTION_DIM",
    "MOTION_FPS",
    "MotionClip",
    "MotionStats",
    "RootStart",
    "append_camera_root",
    "canonicalize",
    "check_fps",
    "clip_joints",
    "clip_vertices",
    "decode",
    "encode",
    "ground",
    "resample",
    "transform_ground_plane",
]
