"""Per-frame foot contacts of a clip, read from its feet: how high each foot's lowest point is and how fast
the foot moves over the floor.

The 136-d representation has no contact channels, so contacts come from the motion itself. A foot is in
contact when its lowest vertex is near the floor under the clip at that moment and it moves slowly; a
frame is in flight when even the lower foot is well above that floor. "The floor" is a running low
percentile of the lower foot's height, not z = 0: generated motion drifts by centimetres, and a
contact is what the cleanup that puts it back on z = 0 (`motion.cleanup`) needs to know first.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import torch
from scipy.ndimage import percentile_filter

from odoriko_core.body.model import BodyModel
from odoriko_core.motion.clip import MotionClip
from odoriko_core.motion.kinematics import _check_body, clip_joints
from odoriko_core.skeleton import SMPL_JOINT_NAMES

SIDES = ("left", "right")
ANKLES = tuple(SMPL_JOINT_NAMES.index(f"{side}_ankle") for side in SIDES)
TOES = tuple(SMPL_JOINT_NAMES.index(f"{side}_foot") for side in SIDES)

CONTACT_HEIGHT = 0.03
"""m above the running floor within which a foot can bear weight (a heel or toe rocker stays inside it)."""
CONTACT_SPEED = 0.05
"""m/frame (1 m/s at 20 fps): faster than this a foot is swinging, slower it is planted or skating."""
FLIGHT_HEIGHT = 0.05
"""m: both feet this far above the running floor is flight (a jump, a run's float phase)."""
FLAT_HEIGHT = 0.02
"""m: a foot is flat when its ankle and its toe base are both within this of their lowest (5th percentile)
heights over the running floor; a heel strike or a toe-off rolls the foot and lifts one of them."""
FLOOR_WINDOW = 41
"""frames (2 s) of the running floor, and its percentile: a jump's flight is a minority of any 2 s."""
FLOOR_PERCENTILE = 10


@dataclass(frozen=True)
class FootContacts:
    contact: np.ndarray  # (T, 2) bool, left and right
    flat: np.ndarray  # (T, 2) bool, in contact with heel and forefoot down: planted
    flight: np.ndarray  # (T,) bool
    sole_height: np.ndarray  # (T, 2) m, each foot's lowest vertex
    speed: np.ndarray  # (T, 2) m/frame, horizontal speed of each foot (ankle and toe base)
    floor: np.ndarray  # (T,) m, the running floor the heights are read against

    @property
    def support_height(self) -> np.ndarray:
        """(T,) the lower foot's lowest vertex: what stands on the floor when anything does."""
        return self.sole_height.min(axis=1)


@functools.lru_cache(maxsize=8)
def foot_vertex_ids(body: BodyModel) -> tuple[np.ndarray, np.ndarray]:
    """The vertices the left and the right foot move (ankle and toe weights over a half)."""
    weights = body.weights.numpy()
    left, right = (
        np.flatnonzero(weights[:, [ankle, toe]].sum(axis=1) > 0.5) for ankle, toe in zip(ANKLES, TOES, strict=True)
    )
    return left, right


def sole_heights(clip: MotionClip, body: BodyModel) -> np.ndarray:
    """(T, 2) the lowest vertex of each foot at every frame."""
    _check_body(clip, body)
    left, right = foot_vertex_ids(body)
    heights = body.vertex_heights(
        global_orient=clip.global_orient[:, None],
        body_pose=clip.body_pose,
        betas=clip.shape.betas_array()[None],
        transl=clip.transl,
        vertex_ids=np.concatenate((left, right)),
    ).double()
    return torch.stack((heights[:, : len(left)].amin(dim=1), heights[:, len(left) :].amin(dim=1)), dim=1).numpy()


def foot_speeds(joints: np.ndarray) -> np.ndarray:
    """(T, 2) horizontal speed of each foot, the mean of its ankle's and toe base's (m/frame); the first
    frame takes the second's."""
    feet = (joints[:, ANKLES, :2] + joints[:, TOES, :2]) / 2
    speed = np.linalg.norm(np.diff(feet, axis=0), axis=-1)
    return np.concatenate((speed[:1], speed), axis=0) if len(speed) else np.zeros((len(joints), 2))


def foot_contacts(
    clip: MotionClip, body: BodyModel, *, joints: np.ndarray | None = None, speed_limit: float = CONTACT_SPEED
) -> FootContacts:
    """Contacts of every frame; a foot faster than `speed_limit` (m/frame) is not in contact. `joints`
    (T, 24, 3), when the caller has them, saves a forward pass."""
    heights = sole_heights(clip, body)
    joints = clip_joints(clip, body).numpy() if joints is None else joints
    speed = foot_speeds(joints)
    lower = heights.min(axis=1)
    floor = percentile_filter(lower, FLOOR_PERCENTILE, size=min(FLOOR_WINDOW, len(lower)), mode="nearest")
    flight = lower - floor > FLIGHT_HEIGHT
    contact = (heights - floor[:, None] < CONTACT_HEIGHT) & (speed < speed_limit) & ~flight[:, None]
    flat = contact.copy()
    for joints_of_foot in (ANKLES, TOES):
        above = joints[:, joints_of_foot, 2] - floor[:, None]
        flat &= above - np.percentile(above, 5, axis=0) < FLAT_HEIGHT
    return FootContacts(contact=contact, flat=flat, flight=flight, sole_height=heights, speed=speed, floor=floor)


def stances(contact: np.ndarray, *, min_frames: int = 2) -> list[tuple[int, int]]:
    """[start, stop) runs of one foot's contact frames at least `min_frames` long."""
    padded = np.concatenate(([False], contact, [False]))
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True) if b - a >= min_frames]
