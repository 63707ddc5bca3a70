"""Locomotion families: walk, jog, run, side-step and turning on the spot.

Speed manner scales stride amplitude and cadence together (a brisk walk takes longer, quicker steps);
direction either keeps the heading, curves the path, walks a circle or walks backwards (the forward gait
played in reverse phase). Side-steps are their own frontal-plane gait: the leading hip abducts during
its swing, both legs then tilt together through double support (a parallelogram, so neither planted
foot slides) and the trailing leg closes up.
"""

from __future__ import annotations

import numpy as np

from odoriko_core.data.corpus.curves import bump, smoothstep, window
from odoriko_core.data.corpus.gait import GAITS, gait
from odoriko_core.data.corpus.poses import SIDES, Angles, standing_pose
from odoriko_core.data.corpus.segment import Segment
from odoriko_core.data.corpus.subject import Subject

# A full circle needs this long: turning faster would twist a planted foot past the hip's rotation range.
_CIRCLE_SECONDS = 8.5
MANNERS = {"slow": (0.72, 0.86), "normal": (1.0, 1.0), "brisk": (1.15, 1.1)}


def _direction(rng: np.random.Generator, frames: int, fps: float, *, allow_backward: bool) -> tuple[str, np.ndarray]:
    options = ["forward", "forward", "curve_left", "curve_right", "circle_left", "circle_right"]
    if allow_backward:
        options.append("backward")
    duration = frames / fps
    if duration < _CIRCLE_SECONDS:
        options = [o for o in options if not o.startswith("circle")]
    choice = options[int(rng.integers(len(options)))]
    rate = np.zeros(frames)
    if choice.startswith("curve"):
        rate[:] = np.radians(rng.uniform(12.0, 30.0))
    elif choice.startswith("circle"):
        rate[:] = 2 * np.pi / (duration - 1.0)
    if choice.endswith("right"):
        rate = -rate
    return choice, rate


def locomotion(rng: np.random.Generator, subject: Subject, *, family: str, frames: int, fps: float) -> Segment:
    """walk, jog or run."""
    manner = ("slow", "normal", "brisk")[int(rng.integers(3))]
    amplitude, cadence = MANNERS[manner]
    direction, turn_rate = _direction(rng, frames, fps, allow_backward=family == "walk")
    return gait(
        subject.style,
        GAITS[family],
        family=family,
        frames=frames,
        fps=fps,
        amplitude=amplitude * rng.uniform(0.93, 1.07),
        cadence=cadence * rng.uniform(0.95, 1.05),
        turn_rate=turn_rate,
        backward=direction == "backward",
        left_first=bool(rng.integers(2)),
        words={"speed": manner, "direction": direction},
    )


def turn(rng: np.random.Generator, subject: Subject, *, frames: int, fps: float) -> Segment:
    """Turning on the spot by small marching steps; the turn fits inside the segment."""
    duration = frames / fps
    # A planted foot turns under the body by hip rotation (±30° about its toe-out), capping the turn rate.
    stance_seconds = GAITS["march"].stance * 120.0 / (GAITS["march"].cadence * subject.style.cadence_scale)
    fastest = min(110.0, 55.0 / stance_seconds)
    fits = [angle for angle in (90.0, 180.0, 360.0) if angle / fastest + 1.2 <= duration] or [90.0]
    angle = fits[int(rng.integers(len(fits)))]
    side = SIDES[int(rng.integers(2))]
    turning = min(duration - 1.0, angle / rng.uniform(0.6 * fastest, fastest))
    start = rng.uniform(0.5, duration - turning - 0.5)
    t = np.arange(frames) / fps
    # A plateau with eased ends, scaled to integrate to exactly the turn angle.
    profile = window(t, (start, start + 0.35), (start + turning - 0.35, start + turning))
    rate = np.radians(angle) * profile / (profile.sum() / fps)
    return gait(
        subject.style,
        GAITS["march"],
        family="turn",
        frames=frames,
        fps=fps,
        turn_rate=rate if side == "left" else -rate,
        left_first=side == "left",
        words={"direction": side, "angle": f"{angle:.0f}"},
    )


def side_step(rng: np.random.Generator, subject: Subject, *, frames: int, fps: float) -> Segment:
    style = subject.style
    a = style.anthropometry
    side = SIDES[int(rng.integers(2))]
    cycle = rng.uniform(0.8, 1.1) / style.tempo_scale
    t = np.arange(frames) / fps
    ease = 0.4
    steps = max(1, int((t[-1] - 2 * ease) / cycle))
    start = (t[-1] - steps * cycle) / 2
    span = np.degrees(rng.uniform(0.2, 0.34) * style.amplitude_scale * style.leg_scale / a.leg_length)
    pose = Angles.repeat(standing_pose(style), frames)
    lead, trail = (side, "right" if side == "left" else "left")
    phase = np.clip((t - start) / cycle, 0.0, steps)
    within = phase - np.floor(np.minimum(phase, steps - 1e-9))
    moving = (phase > 0) & (phase < steps)
    # Leg tilts towards the travel direction (degrees), per the parallelogram cycle in the module doc.
    closing = smoothstep((within - 0.35) / 0.25)
    lead_tilt = span * np.where(within < 0.35, smoothstep(within / 0.35), np.where(within < 0.6, 1 - closing, 0.0))
    trail_tilt = -span * np.where(
        within < 0.35, 0.0, np.where(within < 0.6, closing, 1 - smoothstep((within - 0.6) / 0.35))
    )
    lead_tilt *= moving
    trail_tilt *= moving
    pose[f"{lead}_hip", "abduction"] = pose[f"{lead}_hip", "abduction"] + lead_tilt
    pose[f"{trail}_hip", "abduction"] = pose[f"{trail}_hip", "abduction"] - trail_tilt
    lift_lead = moving * bump(within, 0.18, 0.17)
    lift_trail = moving * bump(within, 0.78, 0.17)
    for leg, lift in ((lead, lift_lead), (trail, lift_trail)):
        pose[f"{leg}_hip", "flexion"] = pose[f"{leg}_hip", "flexion"] + 14.0 * lift
        pose[f"{leg}_knee", "flexion"] = pose[f"{leg}_knee", "flexion"] + 28.0 * lift
    sway = lead_tilt + trail_tilt
    pose["pelvis", "bend_left"] = 0.15 * (sway if lead == "right" else -sway)
    for side_name in SIDES:
        pose[f"{side_name}_shoulder", "abduction"] = pose[f"{side_name}_shoulder", "abduction"] + 6.0 * moving
    flat = np.stack([1.0 - lift_lead, 1.0 - lift_trail] if lead == "left" else [1.0 - lift_trail, 1.0 - lift_lead], 1)
    return Segment.from_rotations(
        "side_step",
        pose.rotations(),
        contact=flat > 0.98,
        flat_feet=flat,
        gaze=0.9,
        words={"direction": side, "count": str(steps)},
    )
