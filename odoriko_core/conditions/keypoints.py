"""2D keypoints (OpenPose-18) → box-normalised, confidence-masked frame features at the motion frame rate.

Normalisation uses one box per clip: the bounding box of every confident joint over the whole clip gives
the centre and the scale (its larger side), so coordinates fall in [-0.5, 0.5] with image axes kept
(x right, y down). A per-frame box would erase what the estimation task must recover: the trajectory
across the frame, jumps and crouches, a dancer coming closer. The clip box is as robust to missing joints
as the joints that remain, and the result does not change when the input is translated or scaled.

Each frame becomes 18 × (x, y, confidence) = 54 numbers; a joint below `min_confidence` (or missing: NaN,
OpenPose's (0, 0, 0)) is (0, 0, 0), and a frame with no confident joint is masked out (no person).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import torch

from odoriko_core.conditions.base import ConditionInputError, EncodedCondition
from odoriko_core.io import (
    MAX_CLIP_SECONDS,
    MAX_KEYPOINT_BYTES,
    MAX_KEYPOINT_FILE_BYTES,
    MAX_KEYPOINT_FILES,
    read_json,
    read_npy,
    read_npz,
)
from odoriko_core.motion.clip import MOTION_FPS, check_fps
from odoriko_core.skeleton import NUM_OPENPOSE_JOINTS

TOKEN_DIM = NUM_OPENPOSE_JOINTS * 3
NUM_BODY25_JOINTS = 25
# BODY_25 is COCO-18 with MidHip inserted at 8 and six foot points appended (19..24): drop those.
BODY25_TO_OPENPOSE18: tuple[int, ...] = (0, 1, 2, 3, 4, 5, 6, 7, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18)


def body25_to_openpose18(keypoints: np.ndarray) -> np.ndarray:
    """(..., 25, C) BODY_25 keypoints → (..., 18, C) in OpenPose-18 (COCO-18) order."""
    keypoints = np.asarray(keypoints)
    if keypoints.shape[-2] != NUM_BODY25_JOINTS:
        raise ValueError(f"BODY_25 keypoints need 25 joints on axis -2, got shape {keypoints.shape}")
    return keypoints[..., BODY25_TO_OPENPOSE18, :]


MAX_PIXEL = 1e6
"""Keypoints are image pixels; far beyond any image they are an error (at 1e308 the box's size overflows)."""


def _as_openpose18(keypoints: np.ndarray, *, name: str) -> np.ndarray:
    """(T, 18|25, 2|3) → (T, 18, 3) float64; 2-channel input counts every finite non-(0, 0) point as seen."""
    keypoints = np.asarray(keypoints, dtype=np.float64)
    if (
        keypoints.ndim != 3
        or keypoints.shape[1] not in (NUM_OPENPOSE_JOINTS, NUM_BODY25_JOINTS)
        or (keypoints.shape[2] not in (2, 3))
    ):
        raise ConditionInputError(
            f"{name} has keypoints of shape {keypoints.shape}; expected (frames, 18, 3) or (frames, 18, 2) "
            "in OpenPose-18 order (BODY_25's 25 joints are accepted too)."
        )
    if keypoints.shape[0] == 0:
        raise ConditionInputError(f"{name} has no frames.")
    coordinates = keypoints[..., :2][np.isfinite(keypoints[..., :2])]
    if coordinates.size and np.abs(coordinates).max() > MAX_PIXEL:
        raise ConditionInputError(
            f"{name} has keypoints {np.abs(coordinates).max():.3g} pixels from the origin; image coordinates "
            f"lie within {MAX_PIXEL:.0e}."
        )
    if keypoints.shape[1] == NUM_BODY25_JOINTS:
        keypoints = body25_to_openpose18(keypoints)
    if keypoints.shape[2] == 2:
        seen = np.all(np.isfinite(keypoints), axis=-1) & np.any(keypoints != 0, axis=-1)
        keypoints = np.concatenate([keypoints, seen[..., None].astype(np.float64)], axis=-1)
    return keypoints


def _frame_number(path: Path) -> tuple[int, ...]:
    return tuple(int(digits) for digits in re.findall(r"\d+", path.name))


def read_openpose_json_folder(folder: str | os.PathLike[str]) -> np.ndarray:
    """(T, 18, 3) pixel keypoints from OpenPose's per-frame `*_keypoints.json` files, in frame order.

    The first listed person is used (OpenPose's `people[0]`); a frame with nobody is all zeros. Both the
    COCO (18 × 3) and the BODY_25 (25 × 3) models' `pose_keypoints_2d` are read.
    """
    folder = Path(folder)
    files = sorted(folder.glob("*_keypoints.json"), key=lambda path: (_frame_number(path), path.name))
    if not files:
        raise ConditionInputError(f"The folder {folder.name} holds no OpenPose *_keypoints.json files.")
    if len(files) > MAX_KEYPOINT_FILES:
        raise ConditionInputError(
            f"The folder {folder.name} holds {len(files)} keypoint files; at most {MAX_KEYPOINT_FILES} are read."
        )
    frames = []
    for path in files:
        try:
            people = read_json(path, max_bytes=MAX_KEYPOINT_FILE_BYTES)["people"]  # type: ignore[index]
            flat = people[0]["pose_keypoints_2d"] if people else [0.0] * TOKEN_DIM
            values = np.asarray(flat, dtype=np.float64)
        except (OSError, UnicodeDecodeError, ValueError, KeyError, IndexError, TypeError) as error:
            raise ConditionInputError(f"{path.name} is not an OpenPose keypoint file: {error!r}") from error
        if values.shape == (NUM_BODY25_JOINTS * 3,):
            frames.append(body25_to_openpose18(values.reshape(NUM_BODY25_JOINTS, 3)))
        elif values.shape == (TOKEN_DIM,):
            frames.append(values.reshape(NUM_OPENPOSE_JOINTS, 3))
        else:
            raise ConditionInputError(
                f"{path.name} has {values.size} pose values; expected 54 (COCO-18) or 75 (BODY_25)."
            )
    return np.stack(frames)


def read_keypoint_array(path: str | os.PathLike[str]) -> tuple[np.ndarray, float | None]:
    """Keypoints from .npy, or .npz (array `keypoints`, or its only array; optional scalar `fps`).

    Returns the raw array and the file's frame rate if it records one. Pickles are never loaded.
    """
    path = Path(path)
    try:
        if path.suffix == ".npy":
            return read_npy(path, name=path.name, max_bytes=MAX_KEYPOINT_BYTES), None
        arrays = read_npz(path, name=path.name, max_bytes=MAX_KEYPOINT_BYTES)
    except ValueError as error:
        raise ConditionInputError(f"Cannot read keypoints from {error}.") from error
    fps = arrays.pop("fps", None)
    if fps is not None and (fps.size != 1 or not np.issubdtype(fps.dtype, np.number)):
        raise ConditionInputError(f"{path.name} has an 'fps' entry that is not a number.")
    if "keypoints" not in arrays and len(arrays) != 1:
        raise ConditionInputError(f"{path.name} holds arrays {sorted(arrays)}; name the keypoints 'keypoints'.")
    keypoints = arrays["keypoints"] if "keypoints" in arrays else next(iter(arrays.values()))
    return keypoints, None if fps is None else float(fps.reshape(()))


def _valid(keypoints: np.ndarray, min_confidence: float) -> np.ndarray:
    confidence = np.nan_to_num(keypoints[..., 2])
    return np.all(np.isfinite(keypoints), axis=-1) & (confidence > 0) & (confidence >= min_confidence)


def resample_keypoints(
    keypoints: np.ndarray, *, source_fps: float, target_fps: float = MOTION_FPS, min_confidence: float = 0.1
) -> np.ndarray:
    """(T, J, 3) at `source_fps` → (round(T · target / source), J, 3) at `target_fps`.

    A joint is interpolated linearly between the two source frames around each target time when it is
    valid in both; otherwise it takes the nearer frame's value if that one is valid, else it is missing
    (zeros). Invalid detections never leak into interpolated positions.
    """
    if source_fps <= 0 or target_fps <= 0:
        raise ConditionInputError(f"Frame rates must be positive, got {source_fps} → {target_fps}.")
    keypoints = np.asarray(keypoints, dtype=np.float64)
    count = keypoints.shape[0]
    valid = _valid(keypoints, min_confidence)
    clean = np.where(valid[..., None], keypoints, 0.0)
    n_out = max(1, int(round(count * target_fps / source_fps)))
    position = np.minimum(np.arange(n_out) * (source_fps / target_fps), count - 1)
    lower = np.floor(position).astype(np.int64)
    upper = np.minimum(lower + 1, count - 1)
    weight = (position - lower)[:, None, None]
    nearer = np.where(weight[:, 0, 0] < 0.5, lower, upper)
    both = (valid[lower] & valid[upper])[..., None]
    blended = (1.0 - weight) * clean[lower] + weight * clean[upper]
    return np.where(both, blended, np.where(valid[nearer][..., None], clean[nearer], 0.0))


def normalize_keypoints(keypoints: np.ndarray, *, min_confidence: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """(T, J, 3) pixels → (T, J, 3) clip-box-normalised with invalid joints zeroed, and the (T,) mask of
    frames that have a confident joint."""
    keypoints = np.asarray(keypoints, dtype=np.float64)
    valid = _valid(keypoints, min_confidence)
    frames = np.any(valid, axis=1)
    if not np.any(frames):
        raise ConditionInputError(f"No person found in the keypoints: no joint reaches confidence {min_confidence}.")
    points = keypoints[..., :2][valid]
    low, high = points.min(axis=0), points.max(axis=0)
    scale = float(np.max(high - low))
    if not scale > 0:
        raise ConditionInputError("The keypoints collapse to a single point; they carry no pose.")
    normalized = np.concatenate([(keypoints[..., :2] - (low + high) / 2) / scale, keypoints[..., 2:3]], axis=-1)
    normalized[..., 2] = np.clip(normalized[..., 2], 0.0, 1.0)
    return np.where(valid[..., None], normalized, 0.0), frames


class KeypointEncoder:
    """OpenPose-18 keypoints (a JSON folder, .npy/.npz, or an array) → `EncodedCondition` with (T, 54)
    features at 20 fps, the person-present frame mask, and the mean over present frames as the global."""

    modality = "keypoints"
    token_dim = TOKEN_DIM
    global_dim = TOKEN_DIM

    def __init__(self, *, min_confidence: float = 0.1, max_duration_s: float = MAX_CLIP_SECONDS) -> None:
        self.min_confidence = min_confidence
        self.max_duration_s = max_duration_s

    def encode(
        self, source: str | os.PathLike[str] | np.ndarray, /, *, source_fps: float | None = None
    ) -> EncodedCondition:
        """`source_fps` is the keypoints' frame rate; without it, a .npz's `fps` entry, else 20 fps."""
        if isinstance(source, np.ndarray):
            return self.encode_array(source, source_fps=MOTION_FPS if source_fps is None else source_fps)
        path = Path(source)
        if path.is_dir():
            keypoints, file_fps = read_openpose_json_folder(path), None
        elif path.suffix in (".npy", ".npz") and path.is_file():
            keypoints, file_fps = read_keypoint_array(path)
        elif not path.exists():
            raise ConditionInputError(f"The keypoint file {path.name} does not exist.")
        else:
            raise ConditionInputError(
                f"{path.name} is not a keypoint file: give a folder of OpenPose *_keypoints.json files, "
                "or a .npy/.npz array of shape (frames, 18, 3)."
            )
        fps = source_fps if source_fps is not None else file_fps if file_fps is not None else MOTION_FPS
        return self.encode_array(keypoints, source_fps=fps, name=path.name)

    def encode_array(
        self, keypoints: np.ndarray, *, source_fps: float = MOTION_FPS, name: str = "the keypoints"
    ) -> EncodedCondition:
        """Encode (T, 18|25, 2|3) pixel keypoints sampled at `source_fps`."""
        try:
            source_fps = check_fps(f"The frame rate of {name}", source_fps)
        except ValueError as error:  # a file's own fps entry reaches here unchecked
            raise ConditionInputError(f"{error}.") from error
        keypoints = _as_openpose18(keypoints, name=name)
        duration = keypoints.shape[0] / source_fps
        if duration > self.max_duration_s:
            raise ConditionInputError(
                f"{name} spans {duration:.0f} s; at most {self.max_duration_s:.0f} s are accepted: crop it."
            )
        if source_fps != MOTION_FPS:
            keypoints = resample_keypoints(
                keypoints, source_fps=source_fps, target_fps=MOTION_FPS, min_confidence=self.min_confidence
            )
        normalized, frames = normalize_keypoints(keypoints, min_confidence=self.min_confidence)
        tokens = torch.from_numpy(normalized.reshape(normalized.shape[0], TOKEN_DIM).astype(np.float32))
        mask = torch.from_numpy(frames)
        return EncodedCondition(
            modality="keypoints",
            tokens=tokens,
            mask=mask,
            global_feature=tokens[mask].mean(dim=0),
            frame_rate=MOTION_FPS,
            extras={"source": name, "source_fps": float(source_fps), "person_frames": int(mask.sum())},
        )
