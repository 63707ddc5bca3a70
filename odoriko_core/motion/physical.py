"""How a clip meets the floor and how hard it moves: the physical measures of `evaluate`, the studio's
Measures table and the exports' metadata, for real and generated motion alike.

Every measure reads the same contacts as the cleanup that fixes them (`motion.contacts`), so a figure
here and a foot held there agree about which frames are planted.

- **skate**: the share of flat-foot frames (heel and forefoot down, `FootContacts.flat`) in which that
  foot's middle slides faster than 2.5 cm/frame (GMD's threshold);
- **float**: the median height of the lower foot's lowest vertex over the frames a foot bears weight, and
  **hover**, the share of those frames in which it is more than 2 cm above the floor;
- **penetration**: the lowest vertex of the whole clip (negative: under the floor);
- **jitter**: the mean magnitude of the joints' third difference (jerk), cm/frame³;
- **peak joint speed**: the fastest any of the 22 joints moves between two frames, m/s (99th percentile
  over frames, so one bad frame shows and a spike of one joint for one frame does not decide it alone);
- **seam pop**: at each seam of a long request, the largest acceleration (the mean over the joints of
  |Δ²p|) within two frames of it over the clip's median (about 1 where nothing happens there; a cut
  between windows that do not meet shows as a spike of a few times the median); the same reading away
  from the seams (`off_seam_pops`) says how often the motion itself reaches as high.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from odoriko_core.body import BodyModel
from odoriko_core.motion import MotionClip, clip_joints
from odoriko_core.motion.cleanup import lowest_heights
from odoriko_core.motion.contacts import foot_contacts

SKATE_SPEED = 0.025  # m/frame
HOVER_HEIGHT = 0.02  # m
SEAM_REACH = 2  # frames either side of a seam


@dataclass(frozen=True)
class PhysicalMeasures:
    skate: float  # share of flat-foot frames, 0..1 (NaN: no flat foot)
    float_cm: float
    hover: float  # share of weight-bearing frames, 0..1
    penetration_cm: float
    jitter_cm: float
    peak_joint_speed_ms: float
    seam_pop: float | None  # None: a clip of one window

    def as_metadata(self) -> dict[str, str]:
        """The figures as an export's metadata strings, under `physical.<name>`."""
        return {f"physical.{name}": "" if value is None else f"{value:.4g}" for name, value in asdict(self).items()}


def pop_profile(joints: np.ndarray) -> np.ndarray:
    """(T - 2,) each frame's acceleration (the mean over the joints of |Δ²p|; entry t is frame t + 1) over
    the clip's median: the reading a seam pop is the peak of."""
    acceleration = np.linalg.norm(np.diff(joints, 2, axis=0), axis=-1).mean(axis=1)
    median = float(np.median(acceleration))
    return acceleration / median if median > 0 else np.full_like(acceleration, np.inf)


def _pop_at(profile: np.ndarray, frame: int) -> float:
    return float(profile[max(frame - 1 - SEAM_REACH, 0) : frame - 1 + SEAM_REACH + 1].max())


def seam_pop(joints: np.ndarray, seams: Sequence[int]) -> float | None:
    """The largest acceleration within `SEAM_REACH` frames of any seam over the clip's median."""
    if not seams:
        return None
    profile = pop_profile(joints)
    return max(_pop_at(profile, s) for s in seams)


def off_seam_pops(joints: np.ndarray, seams: Sequence[int], *, clear: int = 10) -> np.ndarray:
    """The seam pop's reading at every frame at least `clear` frames from any seam and from the clip's
    ends: the clip's own motion, against which a seam is told apart (a heel strike reads 2-3 × anywhere)."""
    profile = pop_profile(joints)
    frames = [f for f in range(clear, len(joints) - clear) if all(abs(f - s) >= clear for s in seams)]
    return np.array([_pop_at(profile, f) for f in frames])


def physical_measures(
    clip: MotionClip, body: BodyModel, *, seams: Sequence[int] = (), joints: np.ndarray | None = None
) -> PhysicalMeasures:
    """The clip's physical measures; `seams` are the frames where a generation window took over. `joints`
    (T, 24, 3), when the caller has them, saves a forward pass."""
    joints = clip_joints(clip, body).numpy() if joints is None else joints
    contacts = foot_contacts(clip, body, joints=joints)
    flat_speeds = contacts.speed[contacts.flat]
    bearing = contacts.contact.any(axis=1)
    joints = joints[:, :22]
    speed = np.linalg.norm(np.diff(joints, axis=0), axis=-1).max(axis=1) * clip.fps
    jerk = np.linalg.norm(np.diff(joints, 3, axis=0), axis=-1) if len(joints) > 3 else np.zeros((1, 22))
    return PhysicalMeasures(
        skate=float(np.mean(flat_speeds > SKATE_SPEED)) if flat_speeds.size else float("nan"),
        float_cm=100 * float(np.median(contacts.support_height[bearing])) if bearing.any() else float("nan"),
        hover=float(np.mean(contacts.support_height[bearing] > HOVER_HEIGHT)) if bearing.any() else float("nan"),
        penetration_cm=100 * float(lowest_heights(clip, body).min()),
        jitter_cm=100 * float(jerk.mean()),
        peak_joint_speed_ms=float(np.percentile(speed, 99)) if len(speed) else 0.0,
        seam_pop=seam_pop(joints, seams),
    )
