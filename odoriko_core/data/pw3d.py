"""3DPW sequences for video-to-motion estimation (Sec. 4.1), and the sample building EMDB shares.

`sequenceFiles/<split>/<sequence>.pkl` is a Python 2 pickle (read with latin1, through the restricted
unpickler) of a dict whose per-actor fields are lists: poses (N, 72), trans (N, 3), betas (>= 10),
genders 'm' / 'f', poses2d (N, 3, 18) OpenPose detections in the COCO-18 order (x, y, confidence
rows) and campose_valid (N,); shared by all actors: cam_poses (N, 4, 4) world → camera and
cam_intrinsics (3, 3). Everything is at the 30 fps of the images.

The world is taken to be y-up and rotated to z-up like AIST++ (`Y_UP_TO_Z_UP`); the world → camera
rotations are re-expressed for the rotated world (R · Cᵀ), so R_camera · R_root is unchanged. Each actor's
frames with a valid camera pose form runs; every run of at least `min_frames` output frames is a sample.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np

from odoriko_core.body.shape import NUM_BETAS, Shape
from odoriko_core.data.resample import TimeGrid, camera_rotation_to_z_up, y_up_to_z_up
from odoriko_core.data.safe_pickle import load_pickle
from odoriko_core.data.sample import (
    SKIPPABLE_ERRORS,
    DatasetFileError,
    DatasetLoader,
    DatasetSample,
    parse_gender,
    require_array,
    require_mapping,
)
from odoriko_core.motion.clip import MOTION_FPS, MotionClip
from odoriko_core.skeleton import NUM_BODY_JOINTS, NUM_OPENPOSE_JOINTS

PW3D_FPS = 30.0
SPLITS = ("train", "validation", "test")


def valid_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) of every run of True in a boolean mask."""
    padded = np.concatenate(([False], np.asarray(mask, dtype=bool), [False]))
    edges = np.flatnonzero(padded[1:] != padded[:-1])
    return [(int(start), int(stop)) for start, stop in zip(edges[::2], edges[1::2], strict=True)]


def require_rotations(array: np.ndarray, what: str, *, path: Path) -> np.ndarray:
    if not np.allclose(array @ np.swapaxes(array, -1, -2), np.eye(3), atol=1e-3) or np.any(np.linalg.det(array) < 0):
        raise DatasetFileError(f"{path}: {what} are not rotations")
    return array


class VideoDatasetLoader(DatasetLoader):
    """What the estimation datasets share: y-up sequences cut into runs of valid frames."""

    min_frames: int

    def _video_samples(
        self,
        *,
        path: Path,
        label: str,
        poses: np.ndarray,
        trans: np.ndarray,
        shape: Shape,
        keypoints: np.ndarray,
        world_to_camera: np.ndarray,
        intrinsics: np.ndarray,
        valid: np.ndarray,
        fps: float,
        metadata: Mapping[str, str],
    ) -> Iterator[DatasetSample]:
        """One v2m sample per run of valid frames: poses (N, 22, 3), keypoints (N, 18, 3), cameras (N, 3, 3)."""
        global_orient, transl = y_up_to_z_up(poses[:, 0], trans)
        rotations = np.concatenate((global_orient[:, None], poses[:, 1:]), axis=1)
        cameras = camera_rotation_to_z_up(world_to_camera)
        runs = valid_runs(valid)
        if not runs:
            self._exclude(path, f"{label}: no valid frames")
        for start, stop in runs:
            # Frames past `stop` are invalid, so the grid may not interpolate towards them.
            grid = TimeGrid.between(num_frames=stop, source_fps=fps, start_s=start / fps)
            if len(grid) < self.min_frames:
                self._exclude(path, f"{label} [{start}:{stop}]: {len(grid)} frames < min_frames {self.min_frames}")
                continue
            run_rotations = grid.axis_angle(rotations)
            clip = MotionClip(
                global_orient=run_rotations[:, 0],
                body_pose=run_rotations[:, 1:],
                transl=grid.linear(transl),
                shape=shape,
                fps=MOTION_FPS,
                metadata={**metadata, "source_fps": f"{fps:g}"},
            )
            self._warn_if_not_upright(clip, path)
            yield DatasetSample(
                clip=clip,
                task="v2m",
                source=f"{path} {label}[{start}:{stop}]",
                shape_known=shape.gender != "neutral",
                keypoints_2d=grid.keypoints(keypoints),
                camera_rotation=grid.matrices(cameras),
                camera_intrinsics=intrinsics,
            )


class ThreeDPW(VideoDatasetLoader):
    """Video-to-motion samples from a 3DPW folder (sequenceFiles/{train,validation,test}/*.pkl).

    `split` reads one of those folders; None reads all three.
    """

    name = "3dpw"

    def __init__(self, root: Path, *, split: str | None = None, min_frames: int = 16) -> None:
        super().__init__()
        self.root = Path(root)
        if split is not None and split not in SPLITS:
            raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
        self.folders = [self.root / "sequenceFiles" / name for name in ((split,) if split else SPLITS)]
        if not any(folder.is_dir() for folder in self.folders):
            raise FileNotFoundError(f"no 3DPW sequence folders under {self.root / 'sequenceFiles'}")
        self.min_frames = min_frames

    def _samples(self) -> Iterator[DatasetSample]:
        for path in (path for folder in self.folders for path in sorted(folder.glob("*.pkl"))):
            try:
                samples = list(self._read(path))
            except SKIPPABLE_ERRORS as error:
                self._skip(path, error)
                continue
            yield from samples

    def _read(self, path: Path) -> Iterator[DatasetSample]:
        data = require_mapping(load_pickle(path), "a 3DPW sequence pickle", path=path)
        cam_poses = require_array(data, "cam_poses", (None, 4, 4), path=path)
        frames = cam_poses.shape[0]
        world_to_camera = require_rotations(cam_poses[:, :3, :3], "cam_poses rotations", path=path)
        intrinsics = require_array(data, "cam_intrinsics", (3, 3), path=path)
        per_actor = {key: data.get(key) for key in ("poses", "trans", "betas", "genders", "poses2d", "campose_valid")}
        for key, value in per_actor.items():
            if not isinstance(value, list | tuple):
                raise DatasetFileError(f"{path}: {key!r} must be a list with one entry per actor, got {value!r:.80}")
        actors = len(per_actor["poses"])
        if actors == 0 or any(len(value) != actors for value in per_actor.values()):
            raise DatasetFileError(f"{path}: per-actor lists differ in length or are empty")
        sequence = str(data.get("sequence", path.stem))
        for actor in range(actors):
            fields = {key: value[actor] for key, value in per_actor.items()}
            poses = require_array(fields, "poses", (frames, 72), path=path)
            betas = require_array(fields, "betas", (None,), path=path).reshape(-1)
            if betas.shape[0] < NUM_BETAS:
                raise DatasetFileError(f"{path}: actor {actor} has {betas.shape[0]} betas, need >= {NUM_BETAS}")
            keypoints = require_array(fields, "poses2d", (frames, 3, NUM_OPENPOSE_JOINTS), path=path)
            valid = np.asarray(fields["campose_valid"])
            if valid.dtype.kind not in "biuf" or valid.size != frames:
                raise DatasetFileError(
                    f"{path}: actor {actor}'s campose_valid must be {frames} flags, got {valid.shape}"
                )
            yield from self._video_samples(
                path=path,
                label=f"actor {actor}",
                poses=poses.reshape(frames, 24, 3)[:, : NUM_BODY_JOINTS + 1],
                trans=require_array(fields, "trans", (frames, 3), path=path),
                shape=Shape(gender=parse_gender(fields["genders"], path=path), betas=betas[:NUM_BETAS]),
                keypoints=keypoints.transpose(0, 2, 1),
                world_to_camera=world_to_camera,
                intrinsics=intrinsics,
                valid=valid.reshape(-1) != 0,
                fps=PW3D_FPS,
                metadata={"dataset": self.name, "name": f"{sequence}/{actor}"},
            )
