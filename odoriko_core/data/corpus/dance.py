"""Dance to a bundled track: a sequence of parametric moves whose accents land on the track's beats.

Time is measured in beats: B(t) interpolates the beat frames librosa found (so uneven beats stay on
the music), and every move is a function of the beat phase u within it. Moves return pelvis offsets,
pelvis and upper-body angles, foot offsets and lifts in the dancer's own frame (left, forward, up);
consecutive moves cross-fade over one beat around their boundary, and the legs come from IK on the
planned foot paths, so planted feet stay planted through sways and bounces. Tempo picks the style:
slow music sways and waves, fast music bounces and kicks.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from odoriko_core.data.corpus.anatomy import NUM_POSED_JOINTS, axis_rotation
from odoriko_core.data.corpus.curves import ramp, smoothstep, window
from odoriko_core.data.corpus.ik import solve_limb
from odoriko_core.data.corpus.poses import SIDES, Angles, standing_pose
from odoriko_core.data.corpus.rig import REST_TO_WORLD
from odoriko_core.data.corpus.segment import Segment
from odoriko_core.data.corpus.subject import Subject

SLOW_BPM, FAST_BPM = 95.0, 125.0


@dataclass
class MovePose:
    """A move's channels over the clip's frames (beat phase may run outside the move; values extend)."""

    pelvis: np.ndarray  # (T, 3) offset (left, forward, up), metres
    feet: np.ndarray  # (T, 2, 3) foot offsets from the dance stance (left, forward, up)
    turn: np.ndarray  # (T,) heading change since the move began, radians
    foot_turn: np.ndarray  # (T, 2) heading each foot is planted at, radians (a stepping turn lags)
    angles: dict[tuple[str, str], np.ndarray] = field(default_factory=dict)  # degrees


@dataclass(frozen=True)
class MoveContext:
    hip: float  # amplitude of pelvis motion (rules R10 × R2)
    arm: float  # amplitude of arm motion
    leg: float  # leg length, metres
    side: float  # +1 leads with the left, −1 with the right
    turn_angle: float  # radians, for turning moves


def _empty(frames: int) -> MovePose:
    return MovePose(
        pelvis=np.zeros((frames, 3)),
        feet=np.zeros((frames, 2, 3)),
        turn=np.zeros(frames),
        foot_turn=np.zeros((frames, 2)),
    )


def _lift(u: np.ndarray, start: float, end: float, height: float) -> np.ndarray:
    x = np.clip((u - start) / (end - start), 0.0, 1.0)
    return height * np.sin(np.pi * x)


def _sway(u: np.ndarray, c: MoveContext) -> MovePose:
    m = _empty(len(u))
    s = np.cos(np.pi * u) * c.side
    m.pelvis[:, 0] = 0.045 * c.hip * s
    m.pelvis[:, 2] = -0.02 - 0.012 * c.hip * np.abs(np.sin(np.pi * u))
    m.angles[("pelvis", "bend_left")] = -5.0 * c.hip * s
    m.angles[("spine", "bend_left")] = 6.0 * c.hip * s
    for side, sign in (("left", 1.0), ("right", -1.0)):
        m.angles[(f"{side}_shoulder", "abduction")] = c.arm * (18.0 + 10.0 * sign * s)
        m.angles[(f"{side}_elbow", "flexion")] = c.arm * (35.0 - 10.0 * sign * s)
    return m


def _step_touch(u: np.ndarray, c: MoveContext) -> MovePose:
    m = _empty(len(u))
    d = 0.18 * c.hip * c.leg / 0.85
    lead, trail = (0, 1) if c.side > 0 else (1, 0)
    m.feet[:, lead, 0] = c.side * d * (ramp(u, 0.3, 1.0) - ramp(u, 3.3, 4.0))
    m.feet[:, trail, 0] = c.side * d * (ramp(u, 1.3, 2.0) - ramp(u, 2.3, 3.0))
    m.feet[:, lead, 2] = _lift(u, 0.3, 1.0, 0.05) + _lift(u, 3.3, 4.0, 0.05)
    m.feet[:, trail, 2] = _lift(u, 1.3, 2.0, 0.04) + _lift(u, 2.3, 3.0, 0.04)
    m.pelvis[:, 0] = m.feet[:, :, 0].mean(axis=1)
    m.pelvis[:, 2] = -0.025 - 0.02 * c.hip * (0.5 + 0.5 * np.cos(2 * np.pi * u))
    m.angles[("pelvis", "bend_left")] = -3.0 * c.hip * np.sin(np.pi * u / 2) * c.side
    clap = 0.5 + 0.5 * np.cos(2 * np.pi * u)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        m.angles[(f"{side}_shoulder", "flexion")] = c.arm * (25.0 + 15.0 * clap)
        m.angles[(f"{side}_shoulder", "abduction")] = c.arm * (25.0 + 10.0 * sign * np.cos(np.pi * u))
        m.angles[(f"{side}_elbow", "flexion")] = c.arm * 75.0
    return m


def _bounce(u: np.ndarray, c: MoveContext) -> MovePose:
    m = _empty(len(u))
    down = 0.5 + 0.5 * np.cos(2 * np.pi * u)  # lowest on each beat
    m.pelvis[:, 2] = -0.02 - 0.05 * c.hip * down
    m.angles[("spine", "flexion")] = 6.0 * down
    m.angles[("pelvis", "anterior_tilt")] = 5.0 * c.hip * down
    alternate = np.cos(np.pi * u)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        m.angles[(f"{side}_shoulder", "flexion")] = c.arm * (45.0 + 35.0 * sign * alternate)
        m.angles[(f"{side}_shoulder", "abduction")] = c.arm * 15.0
        m.angles[(f"{side}_elbow", "flexion")] = c.arm * (95.0 - 15.0 * sign * alternate)
    return m


def _arm_wave(u: np.ndarray, c: MoveContext) -> MovePose:
    m = _empty(len(u))
    m.pelvis[:, 0] = 0.025 * c.hip * np.sin(np.pi * u / 2)
    m.pelvis[:, 2] = -0.02
    for side, lag in (("left", 0.0), ("right", 0.5)):
        phase = np.pi * (u - lag * c.side) / 2
        m.angles[(f"{side}_shoulder", "abduction")] = c.arm * (85.0 + 18.0 * np.sin(phase))
        m.angles[(f"{side}_elbow", "flexion")] = c.arm * (30.0 + 25.0 * np.sin(phase - 0.8))
        m.angles[(f"{side}_wrist", "flexion")] = c.arm * 25.0 * np.sin(phase - 1.6)
    m.angles[("spine", "bend_left")] = 4.0 * np.sin(np.pi * u / 2) * c.side
    return m


def _body_roll(u: np.ndarray, c: MoveContext) -> MovePose:
    m = _empty(len(u))
    phase = np.pi * u
    m.angles[("spine3", "flexion")] = 10.0 * c.hip * np.sin(phase)
    m.angles[("spine2", "flexion")] = 9.0 * c.hip * np.sin(phase - 0.6)
    m.angles[("spine1", "flexion")] = 7.0 * c.hip * np.sin(phase - 1.2)
    m.angles[("pelvis", "anterior_tilt")] = 8.0 * c.hip * np.sin(phase - 1.8)
    m.pelvis[:, 1] = -0.03 * c.hip * np.sin(phase - 2.2)
    m.pelvis[:, 2] = -0.03 - 0.03 * c.hip * (0.5 - 0.5 * np.cos(2 * phase - 2.0))
    for side in SIDES:
        m.angles[(f"{side}_shoulder", "abduction")] = c.arm * 25.0
        m.angles[(f"{side}_shoulder", "flexion")] = c.arm * (15.0 + 10.0 * np.sin(phase - 0.3))
        m.angles[(f"{side}_elbow", "flexion")] = c.arm * 45.0
    return m


def _shimmy(u: np.ndarray, c: MoveContext) -> MovePose:
    m = _empty(len(u))
    fast = np.sin(4 * np.pi * u)
    m.pelvis[:, 2] = -0.04 - 0.015 * c.hip * (0.5 + 0.5 * np.cos(2 * np.pi * u))
    m.angles[("spine", "rotate_left")] = 9.0 * c.hip * fast
    for side, sign in (("left", 1.0), ("right", -1.0)):
        m.angles[(f"{side}_collar", "protraction")] = 8.0 * sign * fast
        m.angles[(f"{side}_shoulder", "abduction")] = c.arm * 35.0
        m.angles[(f"{side}_shoulder", "flexion")] = c.arm * 20.0
        m.angles[(f"{side}_elbow", "flexion")] = c.arm * 85.0
    return m


def _point(u: np.ndarray, c: MoveContext) -> MovePose:
    m = _step_touch(u, MoveContext(c.hip, 0.0, c.leg, c.side, c.turn_angle))
    arm, other = ("right", "left") if c.side > 0 else ("left", "right")
    up = 0.5 + 0.5 * np.cos(np.pi * u)  # up on even beats, down across on odd ones
    m.angles[(f"{arm}_shoulder", "flexion")] = c.arm * (25.0 + 125.0 * up)
    m.angles[(f"{arm}_shoulder", "abduction")] = c.arm * (30.0 * up - 10.0 * (1 - up))
    m.angles[(f"{arm}_elbow", "flexion")] = 8.0 + 10.0 * (1 - up)
    m.angles[(f"{other}_shoulder", "abduction")] = 30.0
    m.angles[(f"{other}_shoulder", "internal")] = 35.0
    m.angles[(f"{other}_elbow", "flexion")] = 95.0
    return m


def _spin(u: np.ndarray, c: MoveContext) -> MovePose:
    """A stepping turn on the spot: small steps every half beat, each foot planted at the heading it
    stepped to (the hip turns it under the body), ending squared up."""
    m = _empty(len(u))
    beats = 4.0
    turning = smoothstep((u - 0.25) / (beats - 0.5))
    m.turn[:] = c.turn_angle * turning
    for foot, first in ((0, 0.0), (1, 0.5)):
        plants = np.arange(first + 0.5, beats + 0.51, 1.0)
        # Each foot lands pre-turned by half of what the body turns while it stands on it.
        heading_at = c.turn_angle * smoothstep((plants + 0.5 - 0.25) / (beats - 0.5))
        previous = np.concatenate(([0.0], heading_at[:-1]))
        for plant, target, before in zip(plants, heading_at, previous, strict=True):
            progress = smoothstep((u - (plant - 0.45)) / 0.45)
            active = u >= plant - 0.45
            m.foot_turn[:, foot] = np.where(active, before + (target - before) * progress, m.foot_turn[:, foot])
            m.feet[:, foot, 2] += _lift(u, plant - 0.45, plant, 0.04)
    m.pelvis[:, 2] = -0.03
    for side in SIDES:
        m.angles[(f"{side}_shoulder", "abduction")] = c.arm * 40.0
        m.angles[(f"{side}_elbow", "flexion")] = c.arm * 70.0
    return m


def _kick_ball_change(u: np.ndarray, c: MoveContext) -> MovePose:
    """Kick (on the beat), step back onto the ball (&), change weight to the other foot (next beat);
    two beats per side."""
    m = _empty(len(u))
    for half, foot in ((0.0, 1 if c.side > 0 else 0), (2.0, 0 if c.side > 0 else 1)):
        v = u - half
        kick = window(v, (0.2, 1.0), (1.0, 1.4))
        m.feet[:, foot, 1] += 0.32 * c.leg * kick - 0.08 * window(v, (1.2, 1.45), (1.7, 1.95))
        m.feet[:, foot, 2] += 0.22 * c.leg * kick + _lift(v, 1.0, 1.5, 0.03)
        other = 1 - foot
        m.feet[:, other, 2] += _lift(v, 1.5, 2.0, 0.03)
        m.angles[("spine", "flexion")] = m.angles.get(("spine", "flexion"), 0.0) - 6.0 * kick
    m.pelvis[:, 2] = -0.03
    for side in SIDES:
        m.angles[(f"{side}_shoulder", "abduction")] = c.arm * 30.0
        m.angles[(f"{side}_shoulder", "flexion")] = c.arm * 25.0
        m.angles[(f"{side}_elbow", "flexion")] = c.arm * 80.0
    return m


@dataclass(frozen=True)
class Move:
    beats: int
    generate: Callable[[np.ndarray, MoveContext], MovePose]
    weights: tuple[float, float, float]  # how often at slow, medium, fast tempo


MOVES: dict[str, Move] = {
    "sway": Move(4, _sway, (3.0, 1.0, 0.3)),
    "arm_wave": Move(4, _arm_wave, (3.0, 1.0, 0.3)),
    "body_roll": Move(4, _body_roll, (2.0, 1.0, 0.5)),
    "step_touch": Move(4, _step_touch, (1.5, 2.0, 1.5)),
    "spin": Move(4, _spin, (0.7, 1.0, 1.0)),
    "point": Move(4, _point, (0.3, 1.5, 1.5)),
    "bounce": Move(4, _bounce, (0.3, 1.5, 3.0)),
    "shimmy": Move(4, _shimmy, (0.3, 1.2, 2.0)),
    "kick_ball_change": Move(4, _kick_ball_change, (0.2, 1.0, 3.0)),
}


def tempo_band(bpm: float) -> int:
    return 0 if bpm < SLOW_BPM else 2 if bpm > FAST_BPM else 1


def _beat_phase(frames: int, beats: np.ndarray) -> np.ndarray:
    """Continuous beat index per frame: linear between beats, extrapolated at the median period."""
    period = float(np.median(np.diff(beats))) if len(beats) > 1 else 10.0
    knots = np.concatenate(([beats[0] - 100 * period], beats, [beats[-1] + 100 * period]))
    index = np.concatenate(([-100.0], np.arange(len(beats), dtype=np.float64), [len(beats) - 1 + 100.0]))
    return np.interp(np.arange(frames, dtype=np.float64), knots, index)


def dance(
    rng: np.random.Generator,
    subject: Subject,
    *,
    frames: int,
    fps: float,
    beats: np.ndarray,
    bpm: float,
    moves: Sequence[str] = tuple(MOVES),
) -> Segment:
    """Dance over `frames` frames whose dance beats (clip frames) are `beats`, at `bpm`, drawing from
    `moves` (all of them by default)."""
    style, rig = subject.style, subject.rig
    a = style.anthropometry
    t = np.arange(frames) / fps
    band = tempo_band(bpm)
    phase = _beat_phase(frames, beats)
    first = int(np.ceil(phase[min(frames - 1, int(0.6 * fps))]))
    names = list(moves)
    weights = np.array([MOVES[n].weights[band] for n in names])
    context = MoveContext(
        hip=style.dance_hip_scale * style.amplitude_scale * rng.uniform(0.85, 1.15),
        arm=style.amplitude_scale * (1.1 if not style.female else 1.0) * rng.uniform(0.85, 1.1),
        leg=a.leg_length,
        side=1.0,
        turn_angle=0.0,
    )
    plan: list[tuple[str, float, MoveContext]] = []
    start = float(first)
    while start < phase[-1]:
        name = names[int(rng.choice(len(names), p=weights / weights.sum()))]
        # Spins are half turns: stepping every half beat keeps each planted foot within the hip's rotation.
        move_context = MoveContext(
            context.hip, context.arm, context.leg, 1.0 if rng.random() < 0.5 else -1.0, np.pi * rng.choice([-1, 1])
        )
        plan.append((name, start, move_context))
        start += MOVES[name].beats
    envelope = window(t, (0.0, 0.6), (t[-1] - 0.5, t[-1]))

    total = _empty(frames)
    heading = np.zeros(frames)
    for k, (name, begin, move_context) in enumerate(plan):
        end = begin + MOVES[name].beats
        # Partition of unity: each move fades in over the beat before its start, out over the beat
        # before the next one starts.
        weight = smoothstep(phase - begin + 0.5) - (smoothstep(phase - end + 0.5) if k < len(plan) - 1 else 0.0)
        pose = MOVES[name].generate(phase - begin, move_context)
        total.pelvis += weight[:, None] * pose.pelvis
        total.feet += weight[:, None, None] * pose.feet
        heading += pose.turn
        total.foot_turn += pose.foot_turn - pose.turn[:, None]
        for key, value in pose.angles.items():
            total.angles[key] = total.angles.get(key, 0.0) + weight * value

    angles = Angles.repeat(standing_pose(style), frames)
    for (joint, dof), value in total.angles.items():
        names_ = ["spine1", "spine2", "spine3"] if joint == "spine" else [joint]
        for name in names_:
            angles[name, dof] = angles[name, dof] + envelope * value / len(names_)
    local = angles.rotations()

    stand = subject.standing
    world = local.copy()
    world[:, 0] = axis_rotation("z", heading) @ REST_TO_WORLD @ local[:, 0]
    body_to_world = np.array([-1.0, 1.0, 1.0])  # (left, forward, up) → world axes at heading 0
    offset = envelope[:, None] * total.pelvis * body_to_world
    pelvis = np.einsum("tij,tj->ti", axis_rotation("z", heading), offset) + stand.pelvis
    wide = np.array([[-0.04, 0.0, 0.0], [0.04, 0.0, 0.0]])  # dance stance a little wider than standing
    for k, side in enumerate(SIDES):
        foot_heading = heading + total.foot_turn[:, k]
        base = stand.ankles[k] + wide[k] * envelope[:, None]
        planned = base + envelope[:, None] * total.feet[:, k] * body_to_world
        target = np.einsum("tij,tj->ti", axis_rotation("z", foot_heading), planned)
        pole = np.einsum("tij,j->ti", axis_rotation("z", foot_heading), np.array([0.0, 1.0, 0.0]))
        world = solve_limb(rig, world, pelvis, side=side, limb="leg", target=target, pole=pole)
    local[:, 1:NUM_POSED_JOINTS] = world[:, 1:NUM_POSED_JOINTS]
    lifted = total.feet[:, :, 2] * envelope[:, None]
    return Segment.from_rotations(
        "dance",
        local,
        heading_rate=np.concatenate((np.diff(heading), [0.0])),
        contact=lifted < 1e-3,
        flat_feet=np.ones((frames, 2)),
        gaze=0.6,
        words={
            "moves": ",".join(dict.fromkeys(name for name, _, _ in plan)),
            "tempo": ("slow", "medium", "fast")[band],
        },
        accents=[int(b) for b in beats if 0.6 * fps <= b < frames - 0.5 * fps],
    )
