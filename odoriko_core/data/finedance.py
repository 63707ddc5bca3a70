"""FineDance dances with their music: the paper's main music-to-dance data (Sec. 4.1).

FineDance's release stores `motion/<id>.npy` as (T, 315) float: the root translation (3), then 52 joints
× 6D rotation, 30 fps, y up. The 52 joints are SMPL-H's order (root, 21 body joints, 2 × 15 hand joints),
as FineDance's own code reads them (body_pose = joints 1..21 of the SMPL-X forward pass); this loader keeps
the root and the 21 body joints. The 6D is the first two rows of the rotation matrix (PyTorch3D's
matrix_to_rotation_6d, via EDGE's ax_to_6v), this project's convention too. The music is
`music_wav/<id>.wav`, starting with the motion.

FineDance retargets every dancer to one neutral SMPL-X body, so there is no shape to condition on: samples
have shape_known=False (the placeholder token) and the neutral default shape.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import torch

from odoriko_core.data.resample import TimeGrid, y_up_to_z_up
from odoriko_core.data.sample import (
    DatasetFileError,
    DatasetLoader,
    DatasetSample,
    load_npy,
    music_duration,
)
from odoriko_core.motion.clip import MOTION_FPS, MotionClip
from odoriko_core.rotations import matrix_to_axis_angle, rot6d_to_matrix
from odoriko_core.skeleton import NUM_BODY_JOINTS

FINEDANCE_FPS = 30.0
FINEDANCE_COLUMNS = 3 + 52 * 6

# FineDance's own splits (dataset/FineDance_dataset.py, get_train_test_list): FineDance@Genre
# ("cross_genre") and FineDance@Dancer ("cross_dancer"). "ignore" sequences are left out of every split.
PROTOCOLS: dict[str, dict[str, frozenset[str]]] = {
    "cross_genre": {
        "test": frozenset("063 132 143 036 098 198 130 012 211 193 179 065 137 161 092 120 037 109 204 144".split()),
        "val": frozenset(),
        "ignore": frozenset("116 117 118 119 120 121 122 123 202 130".split()),
    },
    "cross_dancer": {
        "test": frozenset("001 002 003 004 005 006 007 008 009 010 011 012 013 124 126 128 130 132".split()),
        "val": frozenset("115 117 119 121 122 135 137 139 141 143 145 147".split()),
        "ignore": frozenset("116 118 120 123 202 159 130".split()),
    },
}
SPLITS = ("train", "val", "test")


def rot6d_to_axis_angle_checked(rot6d: np.ndarray, *, path: Path) -> np.ndarray:
    """(..., 6) → (..., 3); a degenerate 6D (a zero or repeated row) has no rotation and is an error."""
    if np.any(np.linalg.norm(np.cross(rot6d[..., :3], rot6d[..., 3:]), axis=-1) < 1e-6):
        raise DatasetFileError(f"{path}: holds degenerate 6D rotations (zero or parallel rows)")
    return matrix_to_axis_angle(rot6d_to_matrix(torch.from_numpy(rot6d))).numpy()


class FineDance(DatasetLoader):
    """Music-to-dance samples from a FineDance folder (motion/, music_wav/).

    `split` ("train", "val", "test") with `protocol` ("cross_genre" = FineDance@Genre, "cross_dancer")
    keeps that split's sequences; the protocol's ignore list is always excluded. A clip longer than its
    music is cut to it.
    """

    name = "finedance"

    def __init__(
        self, root: Path, *, split: str | None = None, protocol: str = "cross_genre", min_frames: int = 2
    ) -> None:
        super().__init__()
        self.root = Path(root)
        self.motion_dir, self.music_dir = self.root / "motion", self.root / "music_wav"
        if not self.motion_dir.is_dir():
            raise FileNotFoundError(f"FineDance motion folder not found: {self.motion_dir}")
        if protocol not in PROTOCOLS:
            raise ValueError(f"protocol must be one of {tuple(PROTOCOLS)}, got {protocol!r}")
        if split is not None and split not in SPLITS:
            raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
        self.protocol, self.split, self.min_frames = PROTOCOLS[protocol], split, min_frames

    def _in_split(self, name: str) -> bool:
        held_out = self.protocol["test"] | self.protocol["val"]
        if self.split == "train":
            return name not in held_out
        return self.split is None or name in self.protocol[self.split]

    def _samples(self) -> Iterator[DatasetSample]:
        for path in sorted(self.motion_dir.glob("*.npy")):
            if not self._in_split(path.stem):
                continue
            if path.stem in self.protocol["ignore"]:
                self._exclude(path, "in FineDance's ignore list")
                continue
            sample = self._read_checked(path, self._read, min_frames=self.min_frames)
            if sample is not None:
                yield sample

    def _read(self, path: Path) -> DatasetSample:
        motion = load_npy(path)
        if motion.ndim != 2 or motion.shape[1] != FINEDANCE_COLUMNS or motion.shape[0] < 1:
            raise DatasetFileError(f"{path}: expected (T, {FINEDANCE_COLUMNS}) = 3 + 52 × 6D, got {motion.shape}")
        if motion.dtype.kind != "f":
            raise DatasetFileError(f"{path}: expected float data, got {motion.dtype}")
        motion = motion.astype(np.float64)
        if not np.all(np.isfinite(motion)):
            raise DatasetFileError(f"{path}: contains NaN or infinity")
        frames = motion.shape[0]
        rot6d = motion[:, 3:].reshape(frames, 52, 6)[:, : NUM_BODY_JOINTS + 1]
        rotations = rot6d_to_axis_angle_checked(rot6d, path=path)
        global_orient, transl = y_up_to_z_up(rotations[:, 0], motion[:, :3])
        rotations[:, 0] = global_orient

        music_path = self.music_dir / f"{path.stem}.wav"
        grid = TimeGrid.between(num_frames=frames, source_fps=FINEDANCE_FPS, stop_s=music_duration(music_path))
        rotations = grid.axis_angle(rotations)
        clip = MotionClip(
            global_orient=rotations[:, 0],
            body_pose=rotations[:, 1:],
            transl=grid.linear(transl),
            fps=MOTION_FPS,
            metadata={"dataset": self.name, "name": path.stem, "source_fps": f"{FINEDANCE_FPS:g}"},
        )
        begin, end = grid.source_range()
        return DatasetSample(
            clip=clip, task="m2d", source=f"{path}[{begin}:{end}]", shape_known=False, music_path=music_path
        )
