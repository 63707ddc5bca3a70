"""Measure every shape rule of docs/corpus.md back from generated joints.

Each rule compares two bodies doing the same thing with the same random stream; the expected ratio
follows from the rule's formula and the two bodies' measurements, the measured ratio from the joints
alone (gait parameters, jump apex, HEA/HSA/MCD). The tests assert the measured ratios; the docs table
lists both.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from odoriko_core.body import Shape
from odoriko_core.data.corpus.dance import dance
from odoriko_core.data.corpus.gait import GAITS, gait
from odoriko_core.data.corpus.jumps import jump
from odoriko_core.data.corpus.music import track
from odoriko_core.data.corpus.solve import solve
from odoriko_core.data.corpus.subject import Subject, make_subject
from odoriko_core.evaluation.kinematics import (
    gait_parameters,
    hip_ellipse_amplitude,
    hip_semi_major_axis,
    mediolateral_com_displacement,
    treadmill_frame,
)
from odoriko_core.motion import MOTION_FPS

FPS = MOTION_FPS


@dataclass(frozen=True)
class RuleResult:
    rule: str
    comparison: str
    expected: float  # ratio the formulas predict (NaN: only the direction, > 1, is predicted)
    measured: float


def _beta(gender: str, index: int | None = None, value: float = 0.0) -> Subject:
    betas = np.zeros(10)
    if index is not None:
        betas[index] = value
    return make_subject(Shape(gender=gender, betas=tuple(betas)))


def walk_joints(subject: Subject, *, seconds: float = 10.0) -> np.ndarray:
    segment = gait(subject.style, GAITS["walk"], family="walk", frames=int(seconds * FPS), fps=FPS)
    return solve(segment, subject.rig, fps=FPS).pose.positions[:, :22]


def _steady(joints: np.ndarray) -> np.ndarray:
    """The middle of a walk, clear of its start and stop ramps."""
    cut = len(joints) // 5
    return joints[cut:-cut]


def jump_apex(subject: Subject, *, seed: int = 7) -> float:
    """Pelvis rise during flight of one standing jump: apex minus take-off height (metres)."""
    rng = np.random.default_rng(seed)
    segment = jump(rng, subject, frames=60, fps=FPS, forward=False)
    pelvis = solve(segment, subject.rig, fps=FPS).pose.positions[:, 0, 2]
    flying = np.flatnonzero(segment.flight)
    takeoff = flying[0] - 1
    return float(pelvis[flying].max() - pelvis[takeoff])


IN_PLACE_MOVES = ("sway", "step_touch", "bounce", "body_roll", "shimmy")  # no spin: it mixes the axes


def dance_joints(subject: Subject, *, track_id: str = "happy_acoustic_1", seed: int = 11) -> np.ndarray:
    chosen = track(track_id)
    frames = 196
    beats = chosen.dance_beats()
    beats = beats[beats < frames]
    period = float(np.median(np.diff(chosen.dance_beats())))
    segment = dance(
        np.random.default_rng(seed),
        subject,
        frames=frames,
        fps=FPS,
        beats=beats,
        bpm=60 * FPS / period,
        moves=IN_PLACE_MOVES,
    )
    return solve(segment, subject.rig, fps=FPS).pose.positions[:, :22]


def measure() -> list[RuleResult]:
    results = []
    for gender in ("female", "male"):
        short, tall = _beta(gender, 0, -2.0), _beta(gender, 0, 2.0)
        gait_short = gait_parameters(_steady(walk_joints(short)), fps=FPS)
        gait_tall = gait_parameters(_steady(walk_joints(tall)), fps=FPS)
        s, t = short.style, tall.style
        results.append(
            RuleResult(
                "R1 cadence ∝ ℓ^-1/2 (1 − 0.035H)",
                f"{gender} β0 −2 / +2",
                s.cadence_scale / t.cadence_scale,
                gait_short.cadence / gait_tall.cadence,
            )
        )
        results.append(
            RuleResult(
                "R2 stride length ∝ ℓ · (1 − 0.07H)",
                f"{gender} β0 +2 / −2",
                (t.leg_scale * t.amplitude_scale) / (s.leg_scale * s.amplitude_scale),
                gait_tall.stride_length / gait_short.stride_length,
            )
        )
        slim, heavy = _beta(gender, 1, -2.0), _beta(gender, 1, 2.0)
        gait_slim = gait_parameters(_steady(walk_joints(slim)), fps=FPS)
        gait_heavy = gait_parameters(_steady(walk_joints(heavy)), fps=FPS)
        h, m = heavy.style, slim.style
        results.append(
            RuleResult(
                "R1+R2 walking speed (cadence × stride)",
                f"{gender} β1 +2 / −2",
                (h.cadence_scale * h.leg_scale * h.amplitude_scale)
                / (m.cadence_scale * m.leg_scale * m.amplitude_scale),
                gait_heavy.speed / gait_slim.speed,
            )
        )
        results.append(
            RuleResult(
                "R3 step width",
                f"{gender} β1 +2 / −2",
                h.step_width / m.step_width,
                gait_heavy.step_width / gait_slim.step_width,
            )
        )
        results.append(
            RuleResult(
                "R8 jump height ∝ ℓ (1 − 0.2H)",
                f"{gender} β0 +2 / −2",
                t.jump_scale / s.jump_scale,
                jump_apex(tall) / jump_apex(short),
            )
        )
        results.append(
            RuleResult(
                "R8 jump height ∝ ℓ (1 − 0.2H)",
                f"{gender} β1 +2 / −2",
                h.jump_scale / m.jump_scale,
                jump_apex(heavy) / jump_apex(slim),
            )
        )
    female, male = _beta("female"), _beta("male")
    walk_f, walk_m = _steady(walk_joints(female)), _steady(walk_joints(male))
    treadmill_f, treadmill_m = treadmill_frame(walk_f), treadmill_frame(walk_m)
    f, m = female.style, male.style
    results += [
        RuleResult(
            "R5 HEA (walk, treadmill frame)",
            "female / male, β = 0",
            float("nan"),
            hip_ellipse_amplitude(treadmill_f) / hip_ellipse_amplitude(treadmill_m),
        ),
        RuleResult(
            "R5 HSA (walk, treadmill frame)",
            "female / male, β = 0",
            float("nan"),
            hip_semi_major_axis(treadmill_f) / hip_semi_major_axis(treadmill_m),
        ),
        RuleResult(
            "R4 MCD (walk, treadmill frame)",
            "female / male, β = 0",
            f.ml_sway / m.ml_sway,
            mediolateral_com_displacement(treadmill_f) / mediolateral_com_displacement(treadmill_m),
        ),
        RuleResult(
            "R8 jump height", "female / male, β = 0", f.jump_scale / m.jump_scale, jump_apex(female) / jump_apex(male)
        ),
    ]
    dance_f, dance_m = dance_joints(female), dance_joints(male)
    results += [
        RuleResult(
            "R10 HEA (dance)",
            "female / male, β = 0",
            float("nan"),
            hip_ellipse_amplitude(dance_f) / hip_ellipse_amplitude(dance_m),
        ),
        RuleResult(
            "R10 HSA (dance)",
            "female / male, β = 0",
            float("nan"),
            hip_semi_major_axis(dance_f) / hip_semi_major_axis(dance_m),
        ),
        RuleResult(
            "R10 MCD (dance)",
            "female / male, β = 0",
            float("nan"),
            mediolateral_com_displacement(dance_f) / mediolateral_com_displacement(dance_m),
        ),
    ]
    return results
