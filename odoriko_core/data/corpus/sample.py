"""`CorpusSample`: one generated clip with everything the three tasks train on."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from odoriko_core.data.corpus.camera import Camera
from odoriko_core.data.corpus.music import track
from odoriko_core.motion import MotionClip

TASKS = ("t2m", "m2d")


@dataclass(frozen=True)
class CorpusSample:
    """A grounded, canonical clip (lowest foot vertex on z = 0, first frame at the origin facing +y)
    with its captions, the actions it chains, its task and split, music (m2d), beats and 2D keypoints.

    Field names follow what training reads (`clip`, `captions`, `task`, `music_path`, `music_offset_s`,
    `keypoints_2d`, `camera_rotation`, `shape_known`).
    """

    index: int
    clip: MotionClip
    captions: tuple[str, ...]
    template_ids: tuple[str, ...]  # one per caption: the templates it came from
    families: tuple[str, ...]  # the actions, in order
    action_spans: tuple[tuple[int, int], ...]  # [start, stop) frames of each action (cross-fades overlap)
    task: str  # "t2m" or "m2d"
    split: str  # "train" or "heldout"
    music_track: str | None  # bundled track id (m2d)
    music_offset_s: float  # where the clip starts in the track
    beat_frames: np.ndarray  # (B,) clip frames of the track's beats (empty for t2m)
    keypoints_2d: np.ndarray  # (T, 18, 3) OpenPose-18 pixels and confidence
    camera: Camera

    @property
    def camera_rotation(self) -> np.ndarray:
        """(3, 3) world → camera, for `append_camera_root` (the 142-d estimation vector)."""
        return self.camera.rotation

    @property
    def music_path(self) -> Path | None:
        return None if self.music_track is None else track(self.music_track).path

    @property
    def shape_known(self) -> bool:
        return True
