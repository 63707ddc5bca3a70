"""Upper-body and striking actions from a standing stance: wave, clap, punch, kick.

Claps and punches place the wrists with arm IK (hands must meet, fists must reach); waves and kicks
are angle curves. Striking actions shift the weight and counter-rotate the trunk: a punch turns the
chest towards the striking side's opposite, a kick leans the trunk back over the stance foot.
"""

from __future__ import annotations

import numpy as np

from odoriko_core.data.corpus.anatomy import NUM_POSED_JOINTS, J, compose
from odoriko_core.data.corpus.curves import bump, keyframes
from odoriko_core.data.corpus.ik import solve_limb
from odoriko_core.data.corpus.poses import SIDES, Angles, standing_pose
from odoriko_core.data.corpus.rig import REST_TO_WORLD
from odoriko_core.data.corpus.segment import Segment
from odoriko_core.data.corpus.subject import Subject


def _envelope(t: np.ndarray, start: float, end: float, ease: float = 0.45) -> np.ndarray:
    return keyframes(t, [(0.0, 0.0), (start, 0.0), (start + ease, 1.0), (end - ease, 1.0), (end, 0.0)])


def _span(t: np.ndarray, rng: np.random.Generator, *, least: float) -> tuple[float, float]:
    """An action window inside the segment, at least `least` seconds long."""
    total = t[-1]
    length = rng.uniform(min(least, total - 0.2), total - 0.2)
    start = rng.uniform(0.1, total - length)
    return start, start + length


def wave(rng: np.random.Generator, subject: Subject, *, frames: int, fps: float) -> Segment:
    style = subject.style
    t = np.arange(frames) / fps
    hands = ("left", "right", "both")[int(rng.choice(3, p=[0.4, 0.4, 0.2]))]
    start, end = _span(t, rng, least=1.8)
    up = _envelope(t, start, end)
    rate = rng.uniform(1.6, 2.6)
    swing = np.sin(2 * np.pi * rate * (t - start)) * up
    pose = Angles.repeat(standing_pose(style), frames)
    raised = [hands] if hands != "both" else list(SIDES)
    amplitude = rng.uniform(15.0, 25.0) * style.amplitude_scale
    for side in raised:
        pose[f"{side}_shoulder", "abduction"] = pose[f"{side}_shoulder", "abduction"] + rng.uniform(95, 125) * up
        pose[f"{side}_shoulder", "flexion"] = pose[f"{side}_shoulder", "flexion"] + 20.0 * up
        pose[f"{side}_shoulder", "internal"] = pose[f"{side}_shoulder", "internal"] - 80.0 * up
        pose[f"{side}_elbow", "flexion"] = pose[f"{side}_elbow", "flexion"] + (70.0 + amplitude * swing) * up
        pose[f"{side}_wrist", "flexion"] = pose[f"{side}_wrist", "flexion"] - 10.0 * up
    if hands != "both":
        lean = -1.0 if hands == "left" else 1.0
        for spine in ("spine1", "spine2", "spine3"):
            pose[spine, "bend_left"] = pose[spine, "bend_left"] + lean * 1.5 * up
    return Segment.from_rotations(
        "wave", pose.rotations(), flat_feet=np.ones((frames, 2)), gaze=0.9, words={"side": hands}
    )


def _arm_targets(subject: Subject, local: np.ndarray, pose_frames: int) -> tuple[np.ndarray, np.ndarray]:
    world = local.copy()
    world[:, 0] = REST_TO_WORLD @ local[:, 0]
    positions = subject.rig.forward(world, np.zeros((pose_frames, 3))).positions
    return world, positions


def clap(rng: np.random.Generator, subject: Subject, *, frames: int, fps: float) -> Segment:
    style = subject.style
    a = style.anthropometry
    t = np.arange(frames) / fps
    start, end = _span(t, rng, least=1.5)
    up = _envelope(t, start, end, ease=0.35)
    overhead = rng.random() < 0.25
    rate = rng.uniform(1.8, 3.0) * style.tempo_scale
    claps = np.arange(start + 0.4, end - 0.3, 1.0 / rate)
    pose = Angles.repeat(standing_pose(style), frames)
    local = pose.rotations()
    world, positions = _arm_targets(subject, local, frames)
    arm = a.upper_arm_length + a.forearm_length
    reach = (0.2 if overhead else 0.55) * arm
    height = 0.35 * arm if overhead else -0.05 * arm
    centre = positions[:, J["spine3"]] + np.array([0.0, reach, height + (0.25 * arm if overhead else 0.0)])
    # Hands apart between claps, together on each clap (wrist centres a palm's thickness apart).
    apart = np.ones(frames)
    for instant in claps:
        apart = np.minimum(apart, 1.0 - bump(t, instant, 0.5 / rate))
    separation = 0.07 + rng.uniform(0.18, 0.3) * apart
    hanging = positions[:, [J["left_wrist"], J["right_wrist"]]]
    accents = [int(round(c * fps)) for c in claps]
    for index, (side, sign) in enumerate((("left", -1.0), ("right", 1.0))):
        clapping = centre + np.stack((sign * separation / 2, np.zeros(frames), np.zeros(frames)), axis=1)
        target = hanging[:, index] + up[:, None] * (clapping - hanging[:, index])
        pole = np.tile([sign * 0.8, -0.4, -1.0], (frames, 1))
        world = solve_limb(subject.rig, world, np.zeros((frames, 3)), side=side, limb="arm", target=target, pole=pole)
    local[:, 1:NUM_POSED_JOINTS] = world[:, 1:NUM_POSED_JOINTS]
    # Palms turn to face each other (forearm supination at the wrist's twist).
    for side in SIDES:
        wrist = J[f"{side}_wrist"]
        twist = np.stack((np.zeros(frames), np.zeros(frames), np.radians(70.0) * up), axis=1)
        local[:, wrist] = local[:, wrist] @ compose(wrist, twist)
    return Segment.from_rotations(
        "clap",
        local,
        flat_feet=np.ones((frames, 2)),
        gaze=0.9,
        words={"count": str(len(claps)), "where": "overhead" if overhead else ""},
        accents=accents,
    )


def punch(rng: np.random.Generator, subject: Subject, *, frames: int, fps: float) -> Segment:
    style = subject.style
    a = style.anthropometry
    t = np.arange(frames) / fps
    start, end = _span(t, rng, least=1.6)
    guard = _envelope(t, start, end, ease=0.4)
    pattern = ("left", "right", "alternate")[int(rng.integers(3))]
    period = rng.uniform(0.45, 0.7) / style.tempo_scale
    strikes = np.arange(start + 0.5, end - 0.5, period)
    arm = a.upper_arm_length + a.forearm_length
    pose = Angles.repeat(standing_pose(style), frames)
    for side in SIDES:
        pose[f"{side}_knee", "flexion"] = pose[f"{side}_knee", "flexion"] + 10.0 * guard
        pose[f"{side}_hip", "flexion"] = pose[f"{side}_hip", "flexion"] + 8.0 * guard
    pose["pelvis", "anterior_tilt"] = pose["pelvis", "anterior_tilt"] + 4.0 * guard
    extension = {side: np.zeros(frames) for side in SIDES}
    accents = []
    for k, instant in enumerate(strikes):
        side = pattern if pattern != "alternate" else SIDES[k % 2]
        extension[side] += keyframes(
            t, [(instant - 0.16, 0.0), (instant, 1.0), (instant + 0.06, 1.0), (instant + 0.3, 0.0)]
        )
        accents.append(int(round(instant * fps)))
    turn = 14.0 * (extension["right"] - extension["left"]) * style.amplitude_scale
    for spine in ("spine1", "spine2", "spine3"):
        pose[spine, "rotate_left"] = pose[spine, "rotate_left"] + turn / 3
    local = pose.rotations()
    world, positions = _arm_targets(subject, local, frames)
    hanging = positions[:, [J["left_wrist"], J["right_wrist"]]]
    for index, (side, sign) in enumerate((("left", -1.0), ("right", 1.0))):
        shoulder = positions[:, J[f"{side}_shoulder"]]
        chin = positions[:, J["neck"]] + np.array([sign * 0.12, 0.22 * arm, -0.02])
        strike = shoulder + np.array([-sign * 0.06, 0.93 * arm, -0.02])
        target = chin + extension[side][:, None] * (strike - chin)
        target = hanging[:, index] + guard[:, None] * (target - hanging[:, index])
        pole = np.tile([sign * 0.7, -0.5, -1.0], (frames, 1))
        world = solve_limb(subject.rig, world, np.zeros((frames, 3)), side=side, limb="arm", target=target, pole=pole)
    local[:, 1:NUM_POSED_JOINTS] = world[:, 1:NUM_POSED_JOINTS]
    return Segment.from_rotations(
        "punch",
        local,
        flat_feet=np.ones((frames, 2)),
        gaze=0.95,
        words={"side": pattern, "count": str(len(strikes))},
        accents=accents,
    )


def kick(rng: np.random.Generator, subject: Subject, *, frames: int, fps: float) -> Segment:
    style = subject.style
    t = np.arange(frames) / fps
    side = SIDES[int(rng.integers(2))]
    stance = "right" if side == "left" else "left"
    one = rng.uniform(1.0, 1.4) / style.tempo_scale
    start, end = _span(t, rng, least=one + 0.8)
    count = int(rng.integers(1, max(1, int((end - start - 0.6) // one)) + 1))
    height = rng.uniform(55.0, 90.0) * style.amplitude_scale
    weight = _envelope(t, start, start + 0.3 + count * one + 0.3, ease=0.3)
    chamber = np.zeros(frames)
    extend = np.zeros(frames)
    accents = []
    for k in range(count):
        t0 = start + 0.3 + k * one
        chamber += keyframes(t, [(t0, 0.0), (t0 + 0.25 * one, 1.0), (t0 + 0.55 * one, 1.0), (t0 + one, 0.0)]) * (
            (t >= t0) & (t <= t0 + one)
        )
        extend += keyframes(
            t, [(t0 + 0.22 * one, 0.0), (t0 + 0.35 * one, 1.0), (t0 + 0.45 * one, 1.0), (t0 + 0.58 * one, 0.0)]
        ) * ((t >= t0 + 0.22 * one) & (t <= t0 + 0.58 * one))
        accents.append(int(round((t0 + 0.35 * one) * fps)))
    pose = Angles.repeat(standing_pose(style), frames)
    pose[f"{side}_hip", "flexion"] = pose[f"{side}_hip", "flexion"] + 0.8 * height * chamber + 0.2 * height * extend
    pose[f"{side}_knee", "flexion"] = pose[f"{side}_knee", "flexion"] + 100.0 * chamber - 92.0 * extend
    pose[f"{side}_ankle", "dorsiflexion"] = pose[f"{side}_ankle", "dorsiflexion"] - 25.0 * chamber
    # Weight over the stance foot (parallel leg tilt), trunk back against the kick, guard up.
    pose[f"{stance}_hip", "abduction"] = pose[f"{stance}_hip", "abduction"] - 4.0 * weight
    pose[f"{side}_hip", "abduction"] = pose[f"{side}_hip", "abduction"] + 4.0 * weight
    pose[f"{stance}_knee", "flexion"] = pose[f"{stance}_knee", "flexion"] + 12.0 * weight
    pose[f"{stance}_hip", "flexion"] = pose[f"{stance}_hip", "flexion"] + 6.0 * weight
    pose["pelvis", "anterior_tilt"] = pose["pelvis", "anterior_tilt"] - 8.0 * extend + 6.0 * weight
    for spine in ("spine1", "spine2", "spine3"):
        pose[spine, "flexion"] = pose[spine, "flexion"] - 4.0 * extend
    for arm in SIDES:
        pose[f"{arm}_shoulder", "flexion"] = pose[f"{arm}_shoulder", "flexion"] + 45.0 * weight
        pose[f"{arm}_shoulder", "abduction"] = pose[f"{arm}_shoulder", "abduction"] + 15.0 * weight
        pose[f"{arm}_elbow", "flexion"] = pose[f"{arm}_elbow", "flexion"] + 95.0 * weight
    lifted = np.clip(4.0 * (chamber + extend), 0.0, 1.0)
    flat = np.ones((frames, 2))
    flat[:, SIDES.index(side)] = 1.0 - lifted
    return Segment.from_rotations(
        "kick",
        pose.rotations(),
        contact=flat > 0.98,
        flat_feet=flat,
        gaze=0.95,
        words={"side": side, "count": str(count)},
        accents=accents,
    )
