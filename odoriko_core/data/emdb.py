"""EMDB sequences for video-to-motion estimation (Sec. 4.1).

`P<subject>/<sequence>/P<subject>_<sequence>_data.pkl` (EMDB's dataset.md) is a dict: gender, name,
emdb1 / emdb2 flags, n_frames, good_frames_mask (N,), camera {intrinsics (3, 3), extrinsics (N, 4, 4)
world → camera, width, height}, smpl {poses_root (N, 3), poses_body (N, 69), trans (N, 3), betas (10,)}
and kp2d (N, 24, 2), the SMPL joints projected into the image, at the 30 fps of the video.

The paper holds EMDB 1 (the `emdb1` sequences, its evaluation set) out of training: `exclude_emdb1=True`.
EMDB ships no detector keypoints, so the OpenPose-18 keypoints are built from kp2d: the 13 points that
are SMPL joints get confidence 1 where they lie in the image on a good frame, the five face points
(no SMPL joint) confidence 0. The paper runs DWPose on the video instead; run a detector for fidelity.
The world is taken to be y-up, as for 3DPW.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from odoriko_core.body.shape import NUM_BETAS, Shape
from odoriko_core.data.pw3d import VideoDatasetLoader, require_rotations
from odoriko_core.data.safe_pickle import load_pickle
from odoriko_core.data.sample import (
    SKIPPABLE_ERRORS,
    DatasetFileError,
    DatasetSample,
    parse_gender,
    require_array,
    require_mapping,
    require_scalar,
)
from odoriko_core.skeleton import NUM_BODY_JOINTS, NUM_OPENPOSE_JOINTS, OPENPOSE18_FROM_SMPL_JOINT, OPENPOSE18_NAMES

EMDB_FPS = 30.0
_OPENPOSE_SLOTS = np.array([OPENPOSE18_NAMES.index(name) for name in OPENPOSE18_FROM_SMPL_JOINT])
_SMPL_SOURCES = np.array(list(OPENPOSE18_FROM_SMPL_JOINT.values()))


def openpose18_from_smpl_2d(kp2d: np.ndarray, good: np.ndarray, *, width: float, height: float) -> np.ndarray:
    """(N, 24, 2) projected SMPL joints → (N, 18, 3) OpenPose-18; confidence 1 where known, in view, on good frames."""
    keypoints = np.zeros((kp2d.shape[0], NUM_OPENPOSE_JOINTS, 3))
    points = kp2d[:, _SMPL_SOURCES]
    inside = (points[..., 0] >= 0) & (points[..., 0] < width) & (points[..., 1] >= 0) & (points[..., 1] < height)
    keypoints[:, _OPENPOSE_SLOTS, :2] = points
    keypoints[:, _OPENPOSE_SLOTS, 2] = inside & good[:, None]
    return keypoints


class EMDB(VideoDatasetLoader):
    """Video-to-motion samples from an EMDB folder (P0 ... P9)."""

    name = "emdb"

    def __init__(self, root: Path, *, exclude_emdb1: bool = True, min_frames: int = 16) -> None:
        super().__init__()
        self.root = Path(root)
        if not self.root.is_dir():
            raise FileNotFoundError(f"EMDB folder not found: {self.root}")
        self.exclude_emdb1, self.min_frames = exclude_emdb1, min_frames

    def _samples(self) -> Iterator[DatasetSample]:
        for path in sorted(self.root.glob("P*/*/*_data.pkl")):
            try:
                samples = list(self._read(path))
            except SKIPPABLE_ERRORS as error:
                self._skip(path, error)
                continue
            yield from samples

    def _read(self, path: Path) -> Iterator[DatasetSample]:
        data = require_mapping(load_pickle(path), "an EMDB sequence pickle", path=path)
        if self.exclude_emdb1 and bool(data.get("emdb1", False)):
            self._exclude(path, "EMDB 1, the paper's evaluation set")
            return
        camera = require_mapping(data.get("camera"), "'camera'", path=path)
        smpl = require_mapping(data.get("smpl"), "'smpl'", path=path)
        extrinsics = require_array(camera, "extrinsics", (None, 4, 4), path=path)
        frames = extrinsics.shape[0]
        poses_root = require_array(smpl, "poses_root", (frames, 3), path=path)
        poses_body = require_array(smpl, "poses_body", (frames, 69), path=path)
        betas = require_array(smpl, "betas", (None,), path=path)
        if betas.shape[0] < NUM_BETAS:
            raise DatasetFileError(f"{path}: 'betas' has {betas.shape[0]} values, need >= {NUM_BETAS}")
        good = require_array(data, "good_frames_mask", (frames,), path=path, kind="bool")
        width = require_scalar(camera, "width", path=path, low=1, high=1e5)
        height = require_scalar(camera, "height", path=path, low=1, high=1e5)
        kp2d = require_array(data, "kp2d", (frames, 24, 2), path=path)
        poses = np.concatenate((poses_root[:, None], poses_body.reshape(frames, 23, 3)[:, :NUM_BODY_JOINTS]), axis=1)
        yield from self._video_samples(
            path=path,
            label=str(data.get("name", path.parent.name)),
            poses=poses,
            trans=require_array(smpl, "trans", (frames, 3), path=path),
            shape=Shape(gender=parse_gender(data.get("gender"), path=path), betas=betas[:NUM_BETAS]),
            keypoints=openpose18_from_smpl_2d(kp2d, good, width=width, height=height),
            world_to_camera=require_rotations(extrinsics[:, :3, :3], "camera extrinsics rotations", path=path),
            intrinsics=require_array(camera, "intrinsics", (3, 3), path=path),
            valid=good,
            fps=EMDB_FPS,
            metadata={"dataset": self.name, "name": str(data.get("name", path.stem))},
        )
