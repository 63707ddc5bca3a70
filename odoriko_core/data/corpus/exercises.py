"""Exercises: squat, lunge, stretch and sitting down onto a (not modelled) chair and standing up.

Squats and sitting keep both feet flat and planted with symmetric legs, so angle curves alone keep the
chain closed; they are written in world leg angles (thigh forward of vertical, shank lean) so balance
reads directly: the trunk leans forward as the hips go back. A lunge is asymmetric with both feet down,
so its legs come from IK on planned foot and pelvis paths.
"""

from __future__ import annotations

import numpy as np

from odoriko_core.data.corpus.anatomy import NUM_POSED_JOINTS, J, axis_rotation, compose
from odoriko_core.data.corpus.curves import keyframes
from odoriko_core.data.corpus.ik import solve_limb
from odoriko_core.data.corpus.poses import SIDES, Angles, add_keyed, leg_from_world, standing_pose
from odoriko_core.data.corpus.rig import REST_TO_WORLD
from odoriko_core.data.corpus.segment import Segment
from odoriko_core.data.corpus.subject import Subject


def _reps(t_end: float, one: float, most: int, rng: np.random.Generator) -> tuple[int, float]:
    fits = max(1, min(most, int(t_end // one)))
    count = int(rng.integers(1, fits + 1))
    return count, rng.uniform(0.0, max(0.0, t_end - count * one)) * 0.5 + 0.15


def squat(rng: np.random.Generator, subject: Subject, *, frames: int, fps: float) -> Segment:
    style = subject.style
    t = np.arange(frames) / fps
    depth = rng.uniform(0.5, 1.0) * (1.0 - 0.12 * max(style.heaviness, 0.0))
    down, hold, up = rng.uniform(0.9, 1.3), rng.uniform(0.0, 0.4), rng.uniform(0.7, 1.0)
    down, up = down / style.tempo_scale, up / style.tempo_scale
    one = down + hold + up + 0.3
    count, start = _reps(t[-1] - 0.6, one, 4, rng)
    arms = ("forward", "clasped", "hips")[int(rng.integers(3))]
    track = [(0.0, 0.0), (start, 0.0)]
    for k in range(count):
        t0 = start + k * one
        track += [(t0 + down, depth), (t0 + down + hold + 1e-3, depth), (t0 + down + hold + up, 0.0)]
        if k < count - 1:
            track.append((t0 + one, 0.0))
    d = keyframes(t, track)
    wide = keyframes(t, [(0.0, 0.0), (0.4, 1.0), (t[-1] - 0.4, 1.0), (t[-1], 0.0)])
    pose = Angles.repeat(standing_pose(style), frames)
    pose["pelvis", "anterior_tilt"] = 22.0 * d
    for side in SIDES:
        pose[f"{side}_hip", "abduction"] = pose[f"{side}_hip", "abduction"] + 7.0 * wide
        pose[f"{side}_hip", "internal"] = pose[f"{side}_hip", "internal"] - 12.0 * wide
        leg_from_world(pose, side, thigh=2.0 + 93.0 * d, shank_lean=1.0 + 31.0 * d)
        if arms == "forward":
            pose[f"{side}_shoulder", "flexion"] = pose[f"{side}_shoulder", "flexion"] + 85.0 * d
        elif arms == "clasped":
            pose[f"{side}_shoulder", "flexion"] = pose[f"{side}_shoulder", "flexion"] + 40.0 * wide
            pose[f"{side}_shoulder", "internal"] = pose[f"{side}_shoulder", "internal"] + 30.0 * wide
            pose[f"{side}_elbow", "flexion"] = pose[f"{side}_elbow", "flexion"] + 85.0 * wide
        else:
            pose[f"{side}_shoulder", "abduction"] = pose[f"{side}_shoulder", "abduction"] + 30.0 * wide
            pose[f"{side}_shoulder", "internal"] = pose[f"{side}_shoulder", "internal"] + 35.0 * wide
            pose[f"{side}_elbow", "flexion"] = pose[f"{side}_elbow", "flexion"] + 90.0 * wide
    for spine in ("spine1", "spine2", "spine3"):
        pose[spine, "flexion"] = pose[spine, "flexion"] + 20.0 * d / 3
    pose["neck", "flexion"] = pose["neck", "flexion"] - 10.0 * d
    return Segment.from_rotations(
        "squat",
        pose.rotations(),
        flat_feet=np.ones((frames, 2)),
        gaze=0.5,
        words={
            "count": str(count),
            "depth": "deep" if depth > 0.85 else "shallow" if depth < 0.6 else "",
            "arms": arms,
        },
    )


def sit_stand(rng: np.random.Generator, subject: Subject, *, frames: int, fps: float) -> Segment:
    """Sits down on a chair behind it and stands back up."""
    style = subject.style
    t = np.arange(frames) / fps
    descend, rise = rng.uniform(1.1, 1.6) / style.tempo_scale, rng.uniform(1.0, 1.4) / style.tempo_scale
    seated = max(0.4, t[-1] - descend - rise - rng.uniform(0.3, 0.8))
    t0 = rng.uniform(0.15, max(0.15, t[-1] - descend - seated - rise - 0.1))
    t1, t2 = t0 + descend, t0 + descend + seated
    keys = {
        "thigh": [
            (0, 0),
            (t0, 0),
            (t0 + 0.6 * descend, 55),
            (t1, 86),
            (t2, 86),
            (t2 + 0.45 * rise, 60),
            (t2 + rise, 0),
        ],
        "shank": [(0, 0), (t0, 0), (t0 + 0.5 * descend, 12), (t1, 4), (t2, 4), (t2 + 0.3 * rise, 18), (t2 + rise, 0)],
        "trunk": [
            (0, 0),
            (t0, 0),
            (t0 + 0.55 * descend, 38),
            (t1, 10),
            (t2, 10),
            (t2 + 0.35 * rise, 42),
            (t2 + rise, 0),
        ],
        "hands": [(0, 0), (t0 + 0.5 * descend, 0), (t1 + 0.2, 1), (t2 - 0.1, 1), (t2 + 0.3 * rise, 0)],
    }
    value = {name: keyframes(t, track) for name, track in keys.items()}
    pose = Angles.repeat(standing_pose(style), frames)
    pose["pelvis", "anterior_tilt"] = 0.55 * value["trunk"] - 0.15 * value["thigh"]
    for side in SIDES:
        leg_from_world(pose, side, thigh=2.0 + value["thigh"], shank_lean=1.0 + value["shank"])
        pose[f"{side}_hip", "abduction"] = pose[f"{side}_hip", "abduction"] + 5.0 * value["thigh"] / 86
        pose[f"{side}_shoulder", "flexion"] = pose[f"{side}_shoulder", "flexion"] + 35.0 * value["hands"]
        pose[f"{side}_elbow", "flexion"] = pose[f"{side}_elbow", "flexion"] + 40.0 * value["hands"]
        # The arms swing forward to help the rise.
        pose[f"{side}_shoulder", "flexion"] = pose[f"{side}_shoulder", "flexion"] + 0.8 * value["trunk"] * (t > t2)
    for spine in ("spine1", "spine2", "spine3"):
        pose[spine, "flexion"] = pose[spine, "flexion"] + (0.45 * value["trunk"] + 0.15 * value["thigh"]) / 3
    return Segment.from_rotations("sit_stand", pose.rotations(), flat_feet=np.ones((frames, 2)), gaze=0.7, words={})


def lunge(rng: np.random.Generator, subject: Subject, *, frames: int, fps: float) -> Segment:
    """Steps forward into a lunge, holds, pushes back to standing; legs by IK on planned foot paths."""
    style, rig = subject.style, subject.rig
    a = style.anthropometry
    t = np.arange(frames) / fps
    front = SIDES[int(rng.integers(2))]
    step = rng.uniform(0.8, 1.0) * a.leg_length * style.amplitude_scale
    drop = rng.uniform(0.6, 1.0) * 0.36 * a.leg_length * (1.0 - 0.1 * max(style.heaviness, 0.0))
    swing, lower, hold, rise = 0.6, rng.uniform(0.5, 0.8), rng.uniform(0.2, 0.7), rng.uniform(0.5, 0.7)
    swing, lower, rise = swing / style.tempo_scale, lower / style.tempo_scale, rise / style.tempo_scale
    one = 2 * swing + lower + hold + rise + 0.3
    count, start = _reps(t[-1] - 0.3, one, 2, rng)
    stand = subject.standing
    forward_track = [(0.0, 0.0), (start, 0.0)]
    pelvis_forward = [(0.0, 0.0), (start, 0.0)]
    pelvis_down = [(0.0, 0.0), (start, 0.0)]
    for k in range(count):
        t0 = start + k * one
        t_in, t_low, t_hold, t_up, t_back = (
            t0 + swing,
            t0 + swing + lower,
            t0 + swing + lower + hold,
            t0 + swing + lower + hold + rise,
            t0 + 2 * swing + lower + hold + rise,
        )
        forward_track += [(t_in, 1.0), (t_up, 1.0), (t_back, 0.0)]
        pelvis_forward += [(t_in, 0.45), (t_up, 0.45), (t_back, 0.0)]
        pelvis_down += [(t0 + 0.8 * swing, 0.12), (t_low, 1.0), (t_hold, 1.0), (t_up, 0.12), (t_back, 0.0)]
        if k < count - 1:
            for track in (forward_track, pelvis_forward, pelvis_down):
                track.append((t0 + one, 0.0))
    u = keyframes(t, forward_track)
    lift = 0.07 * np.sin(np.pi * u)  # the stepping foot clears the floor
    pelvis = np.tile(stand.pelvis, (frames, 1))
    pelvis[:, 1] += step * keyframes(t, pelvis_forward)
    low = keyframes(t, pelvis_down)
    pelvis[:, 2] -= drop * low
    feet = {side: np.tile(stand.ankles[i], (frames, 1)) for i, side in enumerate(SIDES)}
    feet[front][:, 1] += step * u
    feet[front][:, 2] += lift
    # The rear heel rises as the body lowers: the rear foot rolls about the ball of the foot.
    rear = "right" if front == "left" else "left"
    heel = np.radians(_REAR_HEEL_DEG) * low
    ball = stand.toes[SIDES.index(rear)]
    roll = axis_rotation("x", -heel)
    feet[rear] = ball + np.einsum("tij,j->ti", roll, stand.ankles[SIDES.index(rear)] - ball)

    pose = Angles.repeat(standing_pose(style), frames)
    arms = keyframes(t, [(0.0, 0.0), (0.4, 1.0), (t[-1] - 0.4, 1.0), (t[-1], 0.0)])
    for side in SIDES:
        pose[f"{side}_shoulder", "abduction"] = pose[f"{side}_shoulder", "abduction"] + 30.0 * arms
        pose[f"{side}_shoulder", "internal"] = pose[f"{side}_shoulder", "internal"] + 35.0 * arms
        pose[f"{side}_elbow", "flexion"] = pose[f"{side}_elbow", "flexion"] + 90.0 * arms
    add_keyed(pose, t, {("spine", "flexion"): [(0.0, 0.0), (start + swing, 6.0), (t[-1] - 0.3, 6.0), (t[-1], 0.0)]})
    local = pose.rotations()
    world = local.copy()
    world[:, 0] = REST_TO_WORLD @ local[:, 0]
    pole = np.tile([0.0, 1.0, 0.0], (frames, 1))
    for side in SIDES:
        world = solve_limb(rig, world, pelvis, side=side, limb="leg", target=feet[side], pole=pole)
    knee, ankle = J[f"{rear}_knee"], J[f"{rear}_ankle"]
    knee_world = rig.forward(world, pelvis).rotations[:, knee]
    foot_world = roll @ stand.rotations[ankle]
    world[:, ankle] = np.einsum("tji,tjk->tik", knee_world, foot_world)
    local[:, 1:NUM_POSED_JOINTS] = world[:, 1:NUM_POSED_JOINTS]
    toe = J[f"{rear}_foot"]
    local[:, toe] = local[:, toe] @ compose(toe, np.stack((heel, np.zeros(frames), np.zeros(frames)), axis=1))
    contact = np.ones((frames, 2), dtype=bool)
    contact[:, SIDES.index(front)] = lift < 1e-3
    flat = np.ones((frames, 2))
    flat[:, SIDES.index(rear)] = 0.0
    return Segment.from_rotations(
        "lunge",
        local,
        contact=contact,
        flat_feet=flat,
        gaze=0.8,
        words={"side": front, "count": str(count)},
    )


_REAR_HEEL_DEG = 35.0  # heel raise of the rear foot at the bottom of a lunge

_STRETCHES = {
    "reach_up": {("shoulder", "flexion"): 168.0, ("elbow", "flexion"): -8.0, ("spine", "flexion"): -9.0},
    "side_bend": {("shoulder", "flexion"): 160.0, ("elbow", "flexion"): -5.0, ("spine", "bend_left"): 27.0},
    "forward_fold": {
        ("pelvis", "anterior_tilt"): 52.0,
        ("hip", "flexion"): 44.0,
        ("spine", "flexion"): 33.0,
        ("neck", "flexion"): 12.0,
        ("shoulder", "flexion"): 62.0,
    },
    "twist": {("shoulder", "abduction"): 75.0, ("elbow", "flexion"): 20.0, ("spine", "rotate_left"): 42.0},
    "arm_across": {
        ("lead_shoulder", "flexion"): 88.0,
        ("lead_shoulder", "abduction"): -42.0,
        ("lead_elbow", "flexion"): -5.0,
        ("other_shoulder", "flexion"): 75.0,
        ("other_shoulder", "abduction"): -18.0,
        ("other_elbow", "flexion"): 95.0,
    },
}


def stretch(rng: np.random.Generator, subject: Subject, *, frames: int, fps: float) -> Segment:
    """One to three stretches, each eased in, held and released."""
    style = subject.style
    t = np.arange(frames) / fps
    one = rng.uniform(2.0, 2.8) / style.tempo_scale
    count, start = _reps(t[-1] - 0.3, one, 3, rng)
    names = [list(_STRETCHES)[i] for i in rng.permutation(len(_STRETCHES))[:count]]
    sides = [SIDES[int(rng.integers(2))] for _ in names]
    pose = Angles.repeat(standing_pose(style), frames)
    for k, (name, side) in enumerate(zip(names, sides, strict=True)):
        t0 = start + k * one
        envelope = keyframes(t, [(0.0, 0.0), (t0, 0.0), (t0 + 0.35 * one, 1.0), (t0 + 0.7 * one, 1.0), (t0 + one, 0.0)])
        mirror = 1.0 if side == "left" else -1.0
        other = "right" if side == "left" else "left"
        for (joint, dof), value in _STRETCHES[name].items():
            if joint.startswith(("lead_", "other_")):
                targets = [joint.replace("lead_", f"{side}_").replace("other_", f"{other}_")]
            elif joint in ("shoulder", "elbow", "hip"):
                targets = [f"{s}_{joint}" for s in SIDES]
            else:
                targets = ["spine1", "spine2", "spine3"] if joint == "spine" else [joint]
            share = 1.0 / 3.0 if joint == "spine" else 1.0
            signed = value * (mirror if dof in ("bend_left", "rotate_left") else 1.0)
            for target in targets:
                pose[target, dof] = pose[target, dof] + share * signed * envelope
    return Segment.from_rotations(
        "stretch",
        pose.rotations(),
        flat_feet=np.ones((frames, 2)),
        gaze=0.4,
        words={"moves": ",".join(names), "side": sides[0]},
    )
