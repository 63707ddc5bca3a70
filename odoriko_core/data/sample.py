"""`DatasetSample`, and what every real-dataset loader shares: the skip report and the file checks.

A loader never guesses. A file that is unreadable, truncated or not in its dataset's layout (a missing
key, a wrong shape or dtype, NaN, an impossible frame rate) is logged with its path, recorded in the
loader's `skipped` list and left out; the rest of the dataset still loads.
"""

from __future__ import annotations

import logging
import math
import pickle
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np
import soundfile

from odoriko_core.body.shape import GENDERS
from odoriko_core.data.resample import mean_uprightness
from odoriko_core.io import read_npy, read_npz
from odoriko_core.motion.clip import MOTION_FPS, MotionClip
from odoriko_core.skeleton import NUM_OPENPOSE_JOINTS

TASKS: tuple[str, ...] = ("t2m", "m2d", "v2m")

# Errors a loader turns into a skipped file: everything the readers below raise, and the ValueError that
# MotionClip or Shape raise on values that passed the layout checks but are still impossible.
SKIPPABLE_ERRORS: tuple[type[BaseException], ...] = (ValueError, OSError, pickle.UnpicklingError)

_GENDER_CODES = {"m": "male", "f": "female", "male": "male", "female": "female", "neutral": "neutral"}


class DatasetFileError(ValueError):
    """A dataset file is unreadable or not in its dataset's layout."""


@dataclass(frozen=True)
class SkippedItem:
    """A file (or index row) left out, and why."""

    path: Path
    reason: str


@dataclass(frozen=True)
class DatasetSample:
    """One training example at 20 fps: the motion with its subject's shape, and its task's condition.

    `shape_known=False` means the subject's body is unknown (FineDance, AIST++ without a gender): the
    model then gets the placeholder shape token and `clip.shape` is only the neutral default.
    `camera_rotation` is world → camera for the z-up world, (3, 3) for a static camera or (T, 3, 3).
    `keypoints_2d` are OpenPose-18 (x, y, confidence) in pixels of the image `camera_intrinsics` refers to.
    """

    clip: MotionClip
    task: str
    source: str
    shape_known: bool = True
    captions: list[str] = field(default_factory=list)
    music_path: Path | None = None
    music_offset_s: float = 0.0
    keypoints_2d: np.ndarray | None = None
    camera_rotation: np.ndarray | None = None
    camera_intrinsics: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.task not in TASKS:
            raise ValueError(f"task must be one of {TASKS}, got {self.task!r}")
        if not math.isclose(self.clip.fps, MOTION_FPS):
            raise ValueError(f"samples are at {MOTION_FPS:g} fps, got a clip at {self.clip.fps:g} fps")
        frames = self.clip.num_frames
        if self.task == "t2m" and (not self.captions or not all(isinstance(c, str) and c for c in self.captions)):
            raise ValueError("a t2m sample needs at least one non-empty caption")
        if self.task == "m2d" and self.music_path is None:
            raise ValueError("an m2d sample needs its music_path")
        if not (math.isfinite(self.music_offset_s) and self.music_offset_s >= 0):
            raise ValueError(f"music_offset_s must be finite and >= 0, got {self.music_offset_s}")
        if self.task == "v2m" and (self.keypoints_2d is None or self.camera_rotation is None):
            raise ValueError("a v2m sample needs keypoints_2d and camera_rotation")
        if self.keypoints_2d is not None:
            _check_finite(self.keypoints_2d, "keypoints_2d", (frames, NUM_OPENPOSE_JOINTS, 3))
        if self.camera_rotation is not None:
            rotation = np.asarray(self.camera_rotation)
            if rotation.shape not in ((3, 3), (frames, 3, 3)):
                raise ValueError(f"camera_rotation must be (3, 3) or ({frames}, 3, 3), got {rotation.shape}")
            _check_finite(rotation, "camera_rotation", rotation.shape)
            if not np.allclose(rotation @ np.swapaxes(rotation, -1, -2), np.eye(3), atol=1e-4):
                raise ValueError("camera_rotation is not a rotation")
        if self.camera_intrinsics is not None:
            _check_finite(self.camera_intrinsics, "camera_intrinsics", (3, 3))


def _check_finite(array: np.ndarray, name: str, shape: tuple[int, ...]) -> None:
    if np.shape(array) != shape:
        raise ValueError(f"{name} must have shape {shape}, got {np.shape(array)}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} contains NaN or infinity")


class DatasetLoader(ABC):
    """Iterating yields the samples; afterwards `skipped` lists the broken files and `excluded` what the
    dataset's own protocol leaves out (HumanAct12 rows, ignore lists, clips outside the length bounds).
    Each iteration starts both lists afresh."""

    name: ClassVar[str]

    def __init__(self) -> None:
        self.skipped: list[SkippedItem] = []
        self.excluded: list[SkippedItem] = []
        self._log = logging.getLogger(f"odoriko_core.data.{self.name}")

    def __iter__(self) -> Iterator[DatasetSample]:
        self.skipped, self.excluded = [], []
        yield from self._samples()

    @abstractmethod
    def _samples(self) -> Iterator[DatasetSample]: ...

    def _skip(self, path: Path, reason: object) -> None:
        self._log.warning("skipping %s: %s", path, reason)
        self.skipped.append(SkippedItem(Path(path), str(reason)))

    def _exclude(self, path: Path, reason: str) -> None:
        self._log.debug("excluding %s: %s", path, reason)
        self.excluded.append(SkippedItem(Path(path), reason))

    def _read_checked(
        self, path: Path, read: Callable[[Path], DatasetSample], *, min_frames: int
    ) -> DatasetSample | None:
        """`read(path)`, or None with the reason recorded: a broken file is skipped, a short clip excluded."""
        try:
            sample = read(path)
        except SKIPPABLE_ERRORS as error:
            self._skip(path, error)
            return None
        if sample.clip.num_frames < min_frames:
            self._exclude(path, f"{sample.clip.num_frames} frames < min_frames {min_frames}")
            return None
        self._warn_if_not_upright(sample.clip, path)
        return sample

    def _warn_if_not_upright(self, clip: MotionClip, path: Path) -> None:
        """A wrong up-axis assumption shows as a body lying or standing on its head for the whole clip."""
        uprightness = mean_uprightness(clip.global_orient)
        if uprightness < 0.25:
            self._log.warning(
                "%s: the body's spine points along world +z by only %.2f on average after conversion to z-up; "
                "is the dataset's up axis what docs/datasets.md assumes?",
                path,
                uprightness,
            )


def require_array(
    data: Mapping[str, object], key: str, shape: tuple[int | None, ...], *, path: Path, kind: str = "numeric"
) -> np.ndarray:
    """`data[key]` as float64 (or bool for kind="bool"), checked for shape (None = any size) and finite values."""
    if key not in data:
        raise DatasetFileError(f"{path}: missing {key!r} (has {', '.join(sorted(map(str, data))) or 'nothing'})")
    try:
        array = np.asarray(data[key])
    except (TypeError, ValueError) as error:
        raise DatasetFileError(f"{path}: {key!r} is not an array ({error})") from error
    expected_kinds = "b" if kind == "bool" else "fiu"
    if array.dtype.kind not in expected_kinds:
        raise DatasetFileError(f"{path}: {key!r} has dtype {array.dtype}, expected {kind}")
    if array.ndim != len(shape) or any(e is not None and s != e for s, e in zip(array.shape, shape, strict=True)):
        wanted = "(" + ", ".join("*" if e is None else str(e) for e in shape) + ")"
        raise DatasetFileError(f"{path}: {key!r} must have shape {wanted}, got {array.shape}")
    if kind == "bool":
        return array.astype(bool)
    array = array.astype(np.float64)
    if not np.all(np.isfinite(array)):
        raise DatasetFileError(f"{path}: {key!r} contains NaN or infinity")
    return array


def require_scalar(data: Mapping[str, object], key: str, *, path: Path, low: float, high: float) -> float:
    """One number, stored 0-d or (1,), within [low, high]."""
    if key not in data:
        raise DatasetFileError(f"{path}: missing {key!r}")
    array = np.asarray(data[key])
    if array.size != 1 or array.dtype.kind not in "fiu":
        raise DatasetFileError(f"{path}: {key!r} must be one number, got {array!r}")
    value = float(array.reshape(()))
    if not (math.isfinite(value) and low <= value <= high):
        raise DatasetFileError(f"{path}: {key!r} = {value:g} is outside [{low:g}, {high:g}]")
    return value


def require_mapping(data: object, what: str, *, path: Path) -> Mapping[str, object]:
    if not isinstance(data, Mapping):
        raise DatasetFileError(f"{path}: {what} must be a dict, found {type(data).__name__}")
    return data


def parse_gender(value: object, *, path: Path | str) -> str:
    """'m' / 'f' (3DPW), 'male' / 'female' / 'neutral' as str, bytes or a 0-d array (AMASS) → a GENDERS name."""
    if isinstance(value, np.ndarray) and value.size == 1:
        value = value.reshape(()).item()
    if isinstance(value, bytes):
        value = value.decode("latin1")
    gender = _GENDER_CODES.get(value.strip().lower()) if isinstance(value, str) else None
    if gender is None:
        raise DatasetFileError(f"{path}: gender {value!r} is not one of {GENDERS} (or 'm'/'f')")
    return gender


def load_npz(path: Path, keys: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The named arrays that exist in an .npz, read eagerly (each header checked first) so a truncated or
    lying archive fails here."""
    try:
        return read_npz(path, name=str(path), keys=keys)
    except ValueError as error:
        raise DatasetFileError(f"not a readable .npz: {error}") from error


def load_npy(path: Path) -> np.ndarray:
    try:
        return read_npy(path, name=str(path))
    except ValueError as error:
        raise DatasetFileError(f"not a readable .npy: {error}") from error


def music_duration(path: Path) -> float:
    """Length of an audio file in seconds, from its header; a missing or unreadable file is an error."""
    if not path.is_file():
        raise DatasetFileError(f"{path}: music file not found")
    try:
        info = soundfile.info(str(path))
    except (RuntimeError, OSError) as error:  # soundfile.LibsndfileError is a RuntimeError
        raise DatasetFileError(f"{path}: not a readable audio file ({error})") from error
    if info.samplerate <= 0 or info.frames <= 0:
        raise DatasetFileError(f"{path}: audio file holds no samples")
    return info.frames / info.samplerate
