"""Periodic gaits — walk, jog, run, marching on the spot — as joint-angle curves over the stride phase.

Sagittal hip, knee and ankle curves follow normative gait data (Winter 1991; Novacheck 1998 for
running): phase 0 is the left heel strike, the right leg runs half a stride behind. The whole body is
coordinated from the same phase: arms swing against the same-side leg, the pelvis rotates with the
leading leg while the thorax counter-rotates, the pelvis drops on the swing side, and the stance hip
adducts so the pelvis sways over the stance foot. Planted feet keep their yaw while the body turns:
the stance hip rotates by the heading change since the foot landed (split about zero across the
stance), so turning never pivots a planted foot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from odoriko_core.data.corpus.curves import PeriodicCurve, bump, window
from odoriko_core.data.corpus.poses import SIDES, Angles, standing_pose
from odoriko_core.data.corpus.rules import BodyStyle
from odoriko_core.data.corpus.segment import Segment


@dataclass(frozen=True)
class GaitCurves:
    hip: PeriodicCurve  # flexion, degrees
    knee: PeriodicCurve
    ankle: PeriodicCurve  # dorsiflexion
    toe: PeriodicCurve  # extension
    stance: float  # fraction of the stride a foot is on the ground
    cadence: float  # steps per minute at ℓ = 1
    arm_gain: float  # shoulder flexion per degree of same-side hip extension
    elbow: float  # mean elbow flexion
    trunk_lean: float  # forward lean of the trunk
    pelvis_tilt: float  # ± anterior tilt (twice per stride)
    pelvis_list: float  # ± drop of the swing side
    pelvis_rotation: float  # ± rotation with the leading leg
    thorax_rotation: float  # ± counter-rotation of the chest
    flat_stance: bool  # flatten the stance foot (no heel-toe roll)


WALK = GaitCurves(
    hip=PeriodicCurve([(0.0, 24), (0.1, 23), (0.3, 5), (0.5, -12), (0.6, -5), (0.75, 19), (0.87, 27)]),
    knee=PeriodicCurve([(0.0, 4), (0.13, 16), (0.38, 4), (0.6, 37), (0.72, 60), (0.87, 27), (0.96, 3)]),
    ankle=PeriodicCurve([(0.0, -2), (0.07, -6), (0.3, 5), (0.48, 10), (0.62, -15), (0.73, -2), (0.9, 0)]),
    toe=PeriodicCurve([(0.0, 0), (0.4, 2), (0.55, 20), (0.64, 8), (0.78, 0)]),
    stance=0.6,
    cadence=112.0,
    arm_gain=0.55,
    elbow=18.0,
    trunk_lean=3.0,
    pelvis_tilt=2.0,
    pelvis_list=4.0,
    pelvis_rotation=4.0,
    thorax_rotation=3.0,
    flat_stance=False,
)
JOG = GaitCurves(
    hip=PeriodicCurve([(0.0, 26), (0.2, 8), (0.42, -10), (0.6, 8), (0.8, 38), (0.92, 33)]),
    knee=PeriodicCurve([(0.0, 14), (0.15, 32), (0.42, 16), (0.7, 85), (0.88, 40)]),
    ankle=PeriodicCurve([(0.0, 2), (0.15, 14), (0.42, -20), (0.6, -8), (0.85, 2)]),
    toe=PeriodicCurve([(0.0, 0), (0.3, 3), (0.42, 15), (0.55, 5), (0.7, 0)]),
    stance=0.46,
    cadence=158.0,
    arm_gain=0.6,
    elbow=75.0,
    trunk_lean=6.0,
    pelvis_tilt=2.5,
    pelvis_list=4.0,
    pelvis_rotation=4.0,
    thorax_rotation=5.0,
    flat_stance=False,
)
RUN = GaitCurves(
    hip=PeriodicCurve([(0.0, 33), (0.18, 10), (0.36, -14), (0.55, 14), (0.78, 52), (0.9, 42)]),
    knee=PeriodicCurve([(0.0, 20), (0.12, 38), (0.36, 20), (0.66, 108), (0.85, 55), (0.95, 25)]),
    ankle=PeriodicCurve([(0.0, 5), (0.12, 16), (0.36, -26), (0.55, -10), (0.8, 5)]),
    toe=PeriodicCurve([(0.0, 0), (0.25, 4), (0.36, 18), (0.5, 5), (0.65, 0)]),
    stance=0.38,
    cadence=170.0,
    arm_gain=0.8,
    elbow=88.0,
    trunk_lean=10.0,
    pelvis_tilt=3.0,
    pelvis_list=4.0,
    pelvis_rotation=5.0,
    thorax_rotation=7.0,
    flat_stance=False,
)
MARCH = GaitCurves(
    hip=PeriodicCurve([(0.0, 3), (0.45, 2), (0.62, 16), (0.78, 32), (0.92, 12)]),
    knee=PeriodicCurve([(0.0, 4), (0.45, 4), (0.62, 28), (0.78, 52), (0.92, 18)]),
    ankle=PeriodicCurve([(0.0, 0), (0.45, 0), (0.62, -8), (0.78, -12), (0.92, -4)]),
    toe=PeriodicCurve([(0.0, 0), (0.5, 0)]),
    stance=0.55,
    cadence=100.0,
    arm_gain=0.2,
    elbow=20.0,
    trunk_lean=2.0,
    pelvis_tilt=1.0,
    pelvis_list=3.0,
    pelvis_rotation=0.0,
    thorax_rotation=0.0,
    flat_stance=True,
)
GAITS = {"walk": WALK, "jog": JOG, "run": RUN, "march": MARCH}


def _yaw_lock(stance: np.ndarray, heading: np.ndarray, sign: float) -> np.ndarray:
    """Hip rotation (degrees) that keeps a planted foot's yaw fixed while the heading turns."""
    frames = len(stance)
    value = np.zeros(frames)
    edges = np.flatnonzero(np.diff(stance.astype(np.int8)) != 0) + 1
    bounds = np.concatenate(([0], edges, [frames]))
    # Stance runs sweep from −D/2 to +D/2 (D: heading change while planted); swings ease between runs.
    anchors: list[tuple[int, float]] = []
    for start, stop in zip(bounds[:-1], bounds[1:], strict=True):
        if stance[start]:
            turned = heading[stop - 1] - heading[start]
            value[start:stop] = sign * (heading[start:stop] - heading[start] - turned / 2)
            anchors += [(start, value[start]), (stop - 1, value[stop - 1])]
    for start, stop in zip(bounds[:-1], bounds[1:], strict=True):
        if stance[start]:
            continue
        before = [v for f, v in anchors if f < start]
        after = [v for f, v in anchors if f >= stop]
        a = before[-1] if before else (after[0] if after else 0.0)
        b = after[0] if after else a
        u = (np.arange(start, stop) - start + 1) / (stop - start + 1)
        value[start:stop] = a + (b - a) * u * u * (3 - 2 * u)
    return np.degrees(value)


def gait(
    style: BodyStyle,
    curves: GaitCurves,
    *,
    family: str,
    frames: int,
    fps: float,
    amplitude: float = 1.0,
    cadence: float = 1.0,
    turn_rate: np.ndarray | None = None,
    backward: bool = False,
    left_first: bool = True,
    words: dict[str, str] | None = None,
) -> Segment:
    """A gait segment that starts and ends standing; `turn_rate` (rad/s per frame) curves its path."""
    a = style.anthropometry
    t = np.arange(frames) / fps
    stride_hz = curves.cadence * cadence * style.cadence_scale / 120.0
    ease = min(0.7 / stride_hz, 0.3 * frames / fps)
    envelope = window(t, (0.0, ease), (t[-1] - ease, t[-1]))
    # The first swing leg lifts off halfway through the ramp.
    start_phase = curves.stance - stride_hz * ease / 2 + (0.0 if left_first else 0.5)
    direction = -1.0 if backward else 1.0
    phase = start_phase + direction * stride_hz * t
    amp = min(amplitude * style.amplitude_scale, 1.25)

    stand = standing_pose(style)
    pose = Angles.repeat(stand, frames)
    heading_rate = np.zeros(frames) if turn_rate is None else turn_rate * envelope / fps
    heading = np.concatenate(([0.0], np.cumsum(heading_rate[:-1])))
    # Zero at each heel strike, over the stance foot at mid-stance.
    sway = np.degrees(style.ml_sway / a.leg_length) * np.sin(2 * np.pi * phase)
    hip_flex = {}
    for side, offset, sign in (("left", 0.0, 1.0), ("right", 0.5, -1.0)):
        leg_phase = phase + offset
        hip = curves.hip.scaled(leg_phase, amp)
        hip_flex[side] = hip - curves.hip.mean
        knee = 3.0 + amp * (curves.knee(leg_phase) - 3.0)
        knee = knee + (style.hip_ellipse - 1.0) * 10.0 * bump(np.mod(leg_phase + 0.36, 1.0), 0.5, 0.12)
        gait_values = {
            ("hip", "flexion"): hip,
            ("knee", "flexion"): knee,
            ("ankle", "dorsiflexion"): amp * curves.ankle(leg_phase),
            ("foot", "extension"): amp * curves.toe(leg_phase),
            ("hip", "abduction"): pose[f"{side}_hip", "abduction"] - sign * sway,
        }
        for (joint, dof), value in gait_values.items():
            key = (f"{side}_{joint}", dof)
            # Knees and ankles reach full swing early in a start (and keep it late in a stop) so the
            # first and last steps clear the floor instead of shuffling; the hips ramp the step length.
            weight = envelope if joint == "hip" else np.sqrt(envelope)
            pose[key] = pose[key] + weight * (value - pose[key])
        stance = np.mod(leg_phase, 1.0) < curves.stance
        pose[f"{side}_hip", "internal"] = pose[f"{side}_hip", "internal"] + _yaw_lock(stance, heading, sign)

    cycle = 2 * np.pi * phase
    hip_ellipse = style.hip_ellipse
    pose["pelvis", "anterior_tilt"] = envelope * hip_ellipse * curves.pelvis_tilt * np.cos(2 * cycle - 0.6)
    pose["pelvis", "bend_left"] = -envelope * hip_ellipse * curves.pelvis_list * np.sin(cycle + 0.3)
    pose["pelvis", "rotate_left"] = -envelope * amp * curves.pelvis_rotation * np.cos(cycle)
    # The hips absorb the pelvis's list and rotation, so the legs keep their placement under the body:
    # the stance hip adducts as the swing side drops, the feet keep pointing along the path.
    pelvis_list, pelvis_turn = pose["pelvis", "bend_left"], pose["pelvis", "rotate_left"]
    for side, sign in (("left", 1.0), ("right", -1.0)):
        flexion = np.radians(pose[f"{side}_hip", "flexion"])
        pose[f"{side}_hip", "abduction"] = (
            pose[f"{side}_hip", "abduction"] + sign * pelvis_list - sign * pelvis_turn * np.tan(flexion)
        )
        pose[f"{side}_hip", "internal"] = pose[f"{side}_hip", "internal"] + sign * pelvis_turn
    chest_turn = envelope * (amp * curves.pelvis_rotation + curves.thorax_rotation) * np.cos(cycle)
    for joint, share in (("spine1", 0.3), ("spine2", 0.35), ("spine3", 0.35)):
        pose[joint, "rotate_left"] = share * chest_turn
        pose[joint, "bend_left"] = -share * 0.8 * pose["pelvis", "bend_left"]
        pose[joint, "flexion"] = share * envelope * curves.trunk_lean
    for side in SIDES:
        swing = -curves.arm_gain * style.arm_swing_scale * amp * hip_flex[side]
        pose[f"{side}_shoulder", "flexion"] = pose[f"{side}_shoulder", "flexion"] + envelope * swing
        elbow = curves.elbow + 0.4 * np.maximum(swing, 0.0)
        pose[f"{side}_elbow", "flexion"] = pose[f"{side}_elbow", "flexion"] + envelope * (
            elbow - pose[f"{side}_elbow", "flexion"]
        )

    # Both feet are off the ground between the stances of a jog or run.
    flight = (np.mod(phase, 0.5) >= curves.stance) & (envelope > 0.98)
    stance = np.stack([np.mod(phase + offset, 1.0) < curves.stance for offset in (0.0, 0.5)], axis=1)
    contact = stance | (envelope < 0.05)[:, None]
    flat = np.zeros((frames, 2))
    if curves.flat_stance:
        for index, offset in enumerate((0.0, 0.5)):
            flat[:, index] = (np.mod(phase + offset, 1.0) < curves.stance).astype(np.float64)
        flat = np.maximum(flat, 1.0 - envelope[:, None])
    return Segment.from_rotations(
        family,
        pose.rotations(),
        heading_rate=heading_rate,
        flight=flight,
        contact=contact,
        flat_feet=flat,
        gaze=0.85,
        words=words,
    )
