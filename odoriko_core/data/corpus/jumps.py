"""Jumps: two-footed in place or forward, and one-footed hops.

Every jump anticipates (a countermovement crouch with the arms swinging back), pushes off through the
toes as the arms swing up, flies ballistically — flight time from the jump height, T = 2√(2h/g) — and
absorbs the landing with knee and hip flexion before recovering. Height and length scale with the
body's `jump_scale` (leg length, heaviness, gender; see rules R8).
"""

from __future__ import annotations

import numpy as np

from odoriko_core.data.corpus.curves import keyframes
from odoriko_core.data.corpus.poses import SIDES, Angles, standing_pose
from odoriko_core.data.corpus.segment import Segment
from odoriko_core.data.corpus.solve import GRAVITY
from odoriko_core.data.corpus.subject import Subject

# Degrees added to the standing pose at the named instants of one two-footed jump.
_CHANNELS = (
    ("pelvis", "anterior_tilt"),
    ("hip", "flexion"),
    ("knee", "flexion"),
    ("ankle", "dorsiflexion"),
    ("foot", "extension"),
    ("spine", "flexion"),
    ("shoulder", "flexion"),
    ("elbow", "flexion"),
)
_CROUCH = dict(zip(_CHANNELS, (20, 58, 68, 0, 0, 18, -40, 10), strict=True))
_TAKEOFF = dict(zip(_CHANNELS, (3, 2, 3, -32, 25, -2, 150, 8), strict=True))
_FLIGHT = dict(zip(_CHANNELS, (3, 12, 18, -20, 0, 0, 130, 12), strict=True))
_TOUCHDOWN = dict(zip(_CHANNELS, (6, 18, 16, -12, 0, 4, 70, 15), strict=True))
_ABSORB = dict(zip(_CHANNELS, (15, 48, 58, 0, 0, 14, 35, 20), strict=True))
_FORWARD_EXTRA = {
    "crouch": {("pelvis", "anterior_tilt"): 10, ("hip", "flexion"): 10, ("spine", "flexion"): 8},
    "flight": {("hip", "flexion"): 38, ("knee", "flexion"): 40},
    "touchdown": {("hip", "flexion"): 22, ("knee", "flexion"): 26},
    "absorb": {
        ("pelvis", "anterior_tilt"): 5,
        ("hip", "flexion"): 15,
        ("knee", "flexion"): 12,
        ("spine", "flexion"): 8,
    },
}


def _flight_frames(height: float, fps: float) -> int:
    return max(2, int(round(2.0 * np.sqrt(2.0 * height / GRAVITY) * fps)))


def jump(rng: np.random.Generator, subject: Subject, *, frames: int, fps: float, forward: bool) -> Segment:
    style = subject.style
    t = np.arange(frames) / fps
    height = rng.uniform(0.12, 0.3) * style.jump_scale
    length = rng.uniform(0.5, 1.1) * style.jump_scale if forward else 0.0
    flight_frames = _flight_frames(height, fps)
    crouch = rng.uniform(0.35, 0.5) / style.tempo_scale
    push = 0.15
    absorb, recover = 0.22, 0.5 / style.tempo_scale
    one = crouch + push + flight_frames / fps + absorb + recover
    count = int(np.clip((t[-1] - 0.4) // (one + 0.2), 1, 3))
    count = int(rng.integers(1, count + 1))
    gap = rng.uniform(0.15, 0.4)
    start = rng.uniform(0.2, max(0.2, t[-1] - count * (one + gap)))
    depth = float(np.clip(0.7 + 1.2 * height, 0.8, 1.15))

    pose = Angles.repeat(standing_pose(style), frames)
    flight = np.zeros(frames, dtype=bool)
    flat = np.ones((frames, 2))
    velocity = np.full((frames, 2), np.nan)
    channel_keys: dict[tuple[str, str], list[tuple[float, float]]] = {c: [(0.0, 0.0)] for c in _CHANNELS}
    accents = []
    for k in range(count):
        t0 = start + k * (one + gap)
        takeoff = int(np.ceil((t0 + crouch + push) * fps))
        touchdown = takeoff + flight_frames
        accents.append(touchdown)
        flight[takeoff + 1 : touchdown] = True
        # In place the body goes straight up; forward it carries the jump length over the flight.
        velocity[takeoff:touchdown] = (0.0, length / (flight_frames / fps) / fps)
        instants = {
            "start": (t0, {c: 0.0 for c in _CHANNELS}),
            "crouch": (t0 + crouch, {c: v * depth for c, v in _CROUCH.items()}),
            "takeoff": (takeoff / fps, _TAKEOFF),
            "flight": ((takeoff + touchdown) / 2 / fps, _FLIGHT),
            "touchdown": (touchdown / fps, _TOUCHDOWN),
            "absorb": (touchdown / fps + absorb, {c: v * depth for c, v in _ABSORB.items()}),
            "recover": (touchdown / fps + absorb + recover, {c: 0.0 for c in _CHANNELS}),
        }
        for name, (time, values) in instants.items():
            for channel in _CHANNELS:
                extra = _FORWARD_EXTRA.get(name, {}).get(channel, 0.0) if forward else 0.0
                if time > channel_keys[channel][-1][0]:
                    channel_keys[channel].append((time, float(values[channel]) + extra))
        lift = (t > t0 + crouch + 0.4 * push) & (t < touchdown / fps + 0.5 / fps)
        flat[lift] = 0.0
    for (joint, dof), keys in channel_keys.items():
        curve = keyframes(t, keys) if len(keys) > 1 else np.zeros(frames)
        joints = (
            [f"{side}_{joint}" for side in SIDES]
            if joint in ("hip", "knee", "ankle", "foot", "shoulder", "elbow")
            else (["spine1", "spine2", "spine3"] if joint == "spine" else [joint])
        )
        share = 1.0 / 3.0 if joint == "spine" else 1.0
        for name in joints:
            pose[name, dof] = pose[name, dof] + share * curve
    words = {"count": str(count), "height": "high" if height > 0.24 else "small" if height < 0.15 else ""}
    return Segment.from_rotations(
        "jump_forward" if forward else "jump_in_place",
        pose.rotations(),
        flight=flight,
        flight_velocity=velocity,
        contact=flat > 0.5,  # the feet are leaving the floor once they push off through the toes
        flat_feet=flat,
        gaze=0.8,
        words=words,
        accents=accents,
    )


def hop(rng: np.random.Generator, subject: Subject, *, frames: int, fps: float) -> Segment:
    """Hops on one foot, in place or travelling forward; the free leg stays tucked."""
    style = subject.style
    t = np.arange(frames) / fps
    side = SIDES[int(rng.integers(2))]
    free = "right" if side == "left" else "left"
    forward = bool(rng.integers(2))
    height = rng.uniform(0.05, 0.11) * style.jump_scale
    flight_frames = _flight_frames(height, fps)
    contact = rng.uniform(0.28, 0.36) / style.tempo_scale
    period = contact + flight_frames / fps
    lift_in, lift_out = 0.45, 0.45
    count = max(1, int((t[-1] - lift_in - lift_out - 0.3) // period))
    count = int(rng.integers(max(1, count // 2), count + 1))
    start = lift_in + rng.uniform(0.0, max(0.0, t[-1] - lift_in - lift_out - count * period - 0.1))
    end = start + count * period

    pose = Angles.repeat(standing_pose(style), frames)
    tuck = keyframes(t, [(0.0, 0.0), (lift_in, 1.0), (end, 1.0), (end + lift_out, 0.0)])
    pose[f"{free}_hip", "flexion"] = pose[f"{free}_hip", "flexion"] + 28.0 * tuck
    pose[f"{free}_knee", "flexion"] = pose[f"{free}_knee", "flexion"] + 80.0 * tuck
    pose[f"{free}_ankle", "dorsiflexion"] = pose[f"{free}_ankle", "dorsiflexion"] - 15.0 * tuck
    lean = 1.0 if side == "left" else -1.0
    pose[f"{side}_hip", "abduction"] = pose[f"{side}_hip", "abduction"] - 4.0 * tuck
    pose[f"{free}_hip", "abduction"] = pose[f"{free}_hip", "abduction"] + 4.0 * tuck
    for spine in ("spine1", "spine2", "spine3"):
        pose[spine, "bend_left"] = pose[spine, "bend_left"] + lean * 2.0 * tuck
    for arm in SIDES:
        pose[f"{arm}_shoulder", "abduction"] = pose[f"{arm}_shoulder", "abduction"] + 25.0 * tuck
        pose[f"{arm}_elbow", "flexion"] = pose[f"{arm}_elbow", "flexion"] + 20.0 * tuck

    flight = np.zeros(frames, dtype=bool)
    flat = np.ones((frames, 2))
    velocity = np.full((frames, 2), np.nan)
    stance_index = SIDES.index(side)
    bend = np.zeros(frames)
    push = np.zeros(frames)
    accents = []
    for k in range(count):
        landing = start + k * period
        takeoff = int(np.ceil((landing + contact) * fps))
        flight[takeoff + 1 : takeoff + flight_frames] = True
        if forward:
            velocity[takeoff : takeoff + flight_frames] = (0.0, rng.uniform(0.15, 0.3) / (flight_frames / fps) / fps)
        accents.append(int(round(landing * fps)))
        bend += keyframes(t, [(landing - 0.01, 0.0), (landing + 0.4 * contact, 1.0), (landing + contact, 0.0)]) * (
            (t >= landing - 0.01) & (t <= landing + contact)
        )
        push += keyframes(
            t, [(landing + 0.6 * contact, 0.0), (takeoff / fps, 1.0), ((takeoff + flight_frames) / fps, 0.3)]
        ) * ((t >= landing + 0.6 * contact) & (t < (takeoff + flight_frames) / fps))
        flat[(t > landing + 0.75 * contact) & (t < (takeoff + flight_frames - 0.5) / fps), stance_index] = 0.0
    amount = np.clip(height / 0.08, 0.6, 1.4)
    pose[f"{side}_knee", "flexion"] = pose[f"{side}_knee", "flexion"] + 30.0 * amount * bend + 8.0 * tuck
    pose[f"{side}_hip", "flexion"] = pose[f"{side}_hip", "flexion"] + 18.0 * amount * bend + 6.0 * tuck
    pose["pelvis", "anterior_tilt"] = pose["pelvis", "anterior_tilt"] + 6.0 * bend + 4.0 * tuck
    pose[f"{side}_ankle", "dorsiflexion"] = pose[f"{side}_ankle", "dorsiflexion"] - 28.0 * push
    pose[f"{side}_foot", "extension"] = pose[f"{side}_foot", "extension"] + 15.0 * push
    flat[:, 1 - stance_index] = 1.0 - tuck
    contact = np.ones((frames, 2), dtype=bool)
    contact[:, 1 - stance_index] = tuck < 0.02
    return Segment.from_rotations(
        "hop",
        pose.rotations(),
        flight=flight,
        contact=contact,
        flight_velocity=velocity,
        flat_feet=flat,
        gaze=0.85,
        words={"side": side, "count": str(count), "direction": "forward" if forward else "in_place"},
        accents=accents,
    )
