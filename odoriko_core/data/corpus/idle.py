"""Idle: standing without going anywhere — quiet stance, weight shifts, looking around, fidgets, waiting.

What keeps an idle clip alive is small: breathing in the thorax, a slow postural sway, the weight moving
from one leg to the other (the loaded hip adducts, the free knee softens, the pelvis lists), the head
turning to look. Both feet stay flat and planted for the whole clip, so the pelvis moves only by leg
geometry and never travels. Shape acts through R11 (`BodyStyle.idle_sway_scale`: heavier bodies sway and
shift their weight less) and R9 (heavier bodies move more slowly).
"""

from __future__ import annotations

import numpy as np

from odoriko_core.data.corpus.curves import keyframes
from odoriko_core.data.corpus.poses import SIDES, Angles, standing_pose
from odoriko_core.data.corpus.segment import Segment
from odoriko_core.data.corpus.subject import Subject

ACTIVITIES = ("stand", "shift", "look", "fidget", "wait")
ARMS = ("hanging", "crossed", "hips", "behind")


def _breathing_and_sway(pose: Angles, t: np.ndarray, rng: np.random.Generator, scale: float) -> None:
    """Thorax breathing (0.2–0.33 Hz) and a slow anteroposterior and mediolateral postural sway."""
    breath = np.sin(2 * np.pi * rng.uniform(0.2, 0.33) * t + rng.uniform(0, 2 * np.pi))
    for spine, share in (("spine2", 0.4), ("spine3", 0.6)):
        pose[spine, "flexion"] = pose[spine, "flexion"] - 1.2 * share * breath
    for side in SIDES:
        pose[f"{side}_collar", "elevation"] = pose[f"{side}_collar", "elevation"] + 0.8 * breath
    ap = scale * rng.uniform(0.8, 1.6) * np.sin(2 * np.pi * rng.uniform(0.08, 0.15) * t + rng.uniform(0, 2 * np.pi))
    ml = scale * rng.uniform(0.5, 1.2) * np.sin(2 * np.pi * rng.uniform(0.06, 0.12) * t + rng.uniform(0, 2 * np.pi))
    _lean(pose, ap)
    _shift(pose, ml)


def _lean(pose: Angles, degrees: np.ndarray) -> None:
    """Lean the whole body forward as one piece about the ankles, as postural sway does: the pelvis tilts
    and everything above and below it follows (the flat-feet pass turns the ankles)."""
    pose["pelvis", "anterior_tilt"] = pose["pelvis", "anterior_tilt"] + degrees


def _shift(pose: Angles, degrees: np.ndarray) -> None:
    """Move the pelvis to the left (positive) over planted feet: the left hip adducts, the right abducts
    (the flat-feet pass turns the ankles)."""
    pose["left_hip", "abduction"] = pose["left_hip", "abduction"] - degrees
    pose["right_hip", "abduction"] = pose["right_hip", "abduction"] + degrees


def _weight_shifts(pose: Angles, t: np.ndarray, rng: np.random.Generator, scale: float, tempo: float) -> None:
    """Weight moved onto one leg and held, then (70 %) onto the other, else back onto both or off both."""
    start = rng.uniform(0.2, 0.8)
    track: list[tuple[float, float]] = [(0.0, 0.0), (start, 0.0)]
    now, side = start, float(rng.choice((-1.0, 1.0)))
    while True:
        move, hold = rng.uniform(0.7, 1.1) / tempo, rng.uniform(0.8, 2.2)
        if now + move + hold > t[-1] - 0.3:
            break
        now += move
        track.append((now, side))
        now += hold
        track.append((now, side))
        side = -side if rng.random() < 0.7 else 0.0 if side != 0.0 else float(rng.choice((-1.0, 1.0)))
    track.append((min(now + 0.8 / tempo, t[-1]), 0.0))
    load = keyframes(t, track)  # +1 on the left leg, −1 on the right
    _shift(pose, scale * rng.uniform(4.5, 6.5) * load)
    pose["pelvis", "bend_left"] = pose["pelvis", "bend_left"] - scale * 3.0 * load
    for side, sign in (("left", -1.0), ("right", 1.0)):
        free = np.clip(sign * load, 0.0, 1.0)  # this leg carries less weight
        pose[f"{side}_knee", "flexion"] = pose[f"{side}_knee", "flexion"] + scale * 9.0 * free
        pose[f"{side}_hip", "flexion"] = pose[f"{side}_hip", "flexion"] + scale * 4.0 * free


def _glances(pose: Angles, t: np.ndarray, rng: np.random.Generator, tempo: float) -> None:
    """The head turns to look left and right (the thorax follows by a fifth)."""
    track: list[tuple[float, float]] = [(0.0, 0.0)]
    now = rng.uniform(0.2, 0.8)
    while now + 1.6 / tempo < t[-1] - 0.3:
        turn, hold = rng.uniform(0.5, 0.9) / tempo, rng.uniform(0.5, 1.5)
        angle = float(rng.choice((-1.0, 1.0))) * rng.uniform(25.0, 60.0)
        track += [(now, track[-1][1]), (now + turn, angle), (now + turn + hold, angle)]
        now += turn + hold + rng.uniform(0.2, 0.8)
    if t[-1] > track[-1][0]:
        track.append((t[-1], track[-1][1]))
    yaw = keyframes(t, track)
    pitch = keyframes(t, [(0.0, 0.0), (t[-1] / 2, rng.uniform(-8.0, 8.0)), (t[-1], 0.0)])
    pose["neck", "rotate_left"] = pose["neck", "rotate_left"] + 0.4 * yaw
    pose["head", "rotate_left"] = pose["head", "rotate_left"] + 0.4 * yaw
    pose["spine3", "rotate_left"] = pose["spine3", "rotate_left"] + 0.2 * yaw
    pose["head", "flexion"] = pose["head", "flexion"] + pitch


def _arms(pose: Angles, placement: str) -> None:
    """A resting arm placement held for the clip."""
    for side in SIDES:
        if placement == "crossed":
            pose[f"{side}_shoulder", "flexion"] = pose[f"{side}_shoulder", "flexion"] + 35.0
            pose[f"{side}_shoulder", "internal"] = pose[f"{side}_shoulder", "internal"] + 55.0
            pose[f"{side}_elbow", "flexion"] = pose[f"{side}_elbow", "flexion"] + 100.0
        elif placement == "hips":
            pose[f"{side}_shoulder", "abduction"] = pose[f"{side}_shoulder", "abduction"] + 35.0
            pose[f"{side}_shoulder", "internal"] = pose[f"{side}_shoulder", "internal"] + 25.0
            pose[f"{side}_elbow", "flexion"] = pose[f"{side}_elbow", "flexion"] + 85.0
        elif placement == "behind":
            pose[f"{side}_shoulder", "flexion"] = pose[f"{side}_shoulder", "flexion"] - 25.0
            pose[f"{side}_shoulder", "internal"] = pose[f"{side}_shoulder", "internal"] + 30.0
            pose[f"{side}_elbow", "flexion"] = pose[f"{side}_elbow", "flexion"] + 35.0


def _fidgets(pose: Angles, t: np.ndarray, rng: np.random.Generator, scale: float, tempo: float) -> None:
    """Small hand and shoulder movements: a shrug, a hand brought up to the face, hands rubbed together."""
    now = rng.uniform(0.3, 0.9)
    while now + 1.5 / tempo < t[-1] - 0.3:
        kind = int(rng.integers(3))
        length = rng.uniform(1.0, 1.6) / tempo
        envelope = keyframes(
            t, [(0.0, 0.0), (now, 0.0), (now + 0.35 * length, 1.0), (now + 0.65 * length, 1.0), (now + length, 0.0)]
        )
        side = SIDES[int(rng.integers(2))]
        if kind == 0:  # shrug
            for s in SIDES:
                pose[f"{s}_collar", "elevation"] = pose[f"{s}_collar", "elevation"] + 12.0 * envelope
        elif kind == 1:  # a hand to the face
            pose[f"{side}_shoulder", "flexion"] = pose[f"{side}_shoulder", "flexion"] + 55.0 * envelope
            pose[f"{side}_shoulder", "internal"] = pose[f"{side}_shoulder", "internal"] + 25.0 * envelope
            pose[f"{side}_elbow", "flexion"] = pose[f"{side}_elbow", "flexion"] + 115.0 * envelope
        else:  # hands together in front, rubbing
            rub = np.sin(2 * np.pi * 3.0 * (t - now)) * envelope
            for s in SIDES:
                pose[f"{s}_shoulder", "flexion"] = pose[f"{s}_shoulder", "flexion"] + 30.0 * envelope
                pose[f"{s}_shoulder", "internal"] = pose[f"{s}_shoulder", "internal"] + 40.0 * envelope
                pose[f"{s}_elbow", "flexion"] = pose[f"{s}_elbow", "flexion"] + 70.0 * envelope + 6.0 * scale * rub
        now += length + rng.uniform(0.6, 1.8)


def idle(
    rng: np.random.Generator, subject: Subject, *, frames: int, fps: float, activity: str | None = None
) -> Segment:
    """One of the idle activities (drawn unless given) for the whole segment, feet planted throughout."""
    style = subject.style
    t = np.arange(frames) / fps
    drawn = ACTIVITIES[int(rng.choice(len(ACTIVITIES), p=[0.25, 0.2, 0.2, 0.15, 0.2]))]
    activity = drawn if activity is None else activity
    if activity not in ACTIVITIES:
        raise ValueError(f"activity must be one of {ACTIVITIES}, got {activity!r}")
    pose = Angles.repeat(standing_pose(style), frames)
    scale, tempo = style.idle_sway_scale, style.tempo_scale
    _breathing_and_sway(pose, t, rng, scale)
    arms = "hanging"
    if activity in ("shift", "wait"):
        _weight_shifts(pose, t, rng, scale, tempo)
    if activity in ("look", "wait"):
        _glances(pose, t, rng, tempo)
    if activity == "wait":
        arms = ARMS[int(rng.integers(len(ARMS)))]
        _arms(pose, arms)
    if activity == "fidget":
        _fidgets(pose, t, rng, scale, tempo)
    return Segment.from_rotations(
        "idle",
        pose.rotations(),
        flat_feet=np.ones((frames, 2)),
        gaze=0.3 if activity in ("look", "wait") else 0.9,
        words={"activity": activity, "arms": arms},
    )
