"""`MotionClip`: a motion as SMPL parameters in the world frame (z-up, metres), with its subject's shape."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from odoriko_core.body.shape import Shape
from odoriko_core.checks import check_number
from odoriko_core.skeleton import NUM_BODY_JOINTS

MOTION_FPS = 20.0
MAX_WINDOW_FRAMES = 196
MIN_FPS, MAX_FPS = 1.0, 1000.0
"""The frame rates a clip or a keypoint sequence may declare: mocap runs at 30-250 fps and video at up to a
few hundred; a rate outside (1e-300, 1e300, inf) sizes resampling from nonsense."""


def check_fps(name: str, value: object) -> float:
    """A frame rate as a float, if it is a real number in [MIN_FPS, MAX_FPS]."""
    return check_number(name, value, MIN_FPS, MAX_FPS)


def _real_array(value: object, *, name: str) -> np.ndarray:
    if np.iscomplexobj(value):  # numpy would drop the imaginary part with a mere warning
        raise ValueError(f"{name} must be real numbers, got complex values")
    return np.asarray(value, dtype=np.float64)


def _finite_array(value: object, *, name: str, shape: tuple[int, ...]) -> np.ndarray:
    array = _real_array(value, name=name)
    if array.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} contains NaN or infinity")
    return array


@dataclass(frozen=True)
class MotionClip:
    """SMPL parameters per frame: root orientation, the 21 body joints, root translation (axis-angle).

    `transl` is SMPL's translation, not the pelvis position: the pelvis sits at rest_joint[0](β) + transl,
    so the same `transl` puts a tall and a short body's pelvis at different heights.
    """

    global_orient: np.ndarray  # (T, 3)
    body_pose: np.ndarray  # (T, 21, 3)
    transl: np.ndarray  # (T, 3)
    shape: Shape = field(default_factory=Shape)
    fps: float = MOTION_FPS
    metadata: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        global_orient = _real_array(self.global_orient, name="global_orient")
        if global_orient.ndim != 2 or global_orient.shape[0] < 1:
            raise ValueError(f"global_orient must have shape (T, 3), got {global_orient.shape}")
        frames = global_orient.shape[0]
        object.__setattr__(self, "global_orient", _finite_array(global_orient, name="global_orient", shape=(frames, 3)))
        object.__setattr__(
            self, "body_pose", _finite_array(self.body_pose, name="body_pose", shape=(frames, NUM_BODY_JOINTS, 3))
        )
        object.__setattr__(self, "transl", _finite_array(self.transl, name="transl", shape=(frames, 3)))
        if not isinstance(self.shape, Shape):
            raise ValueError(f"shape must be a Shape, got {type(self.shape).__name__}")
        object.__setattr__(self, "fps", check_fps("fps", self.fps))
        object.__setattr__(self, "metadata", {str(k): str(v) for k, v in dict(self.metadata).items()})

    @property
    def num_frames(self) -> int:
        return int(self.global_orient.shape[0])

    @property
    def duration(self) -> float:
        return self.num_frames / self.fps

    def with_shape(self, shape: Shape) -> MotionClip:
        return replace(self, shape=shape)

    def slice(self, start: int, stop: int) -> MotionClip:
        if not 0 <= start < stop <= self.num_frames:
            raise ValueError(f"slice [{start}, {stop}) outside a clip of {self.num_frames} frames")
        return replace(
            self,
            global_orient=self.global_orient[start:stop],
            body_pose=self.body_pose[start:stop],
            transl=self.transl[start:stop],
        )
