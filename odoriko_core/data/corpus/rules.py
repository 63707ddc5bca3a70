"""The shape → kinematics rules: every way a body's measurements change how the corpus moves it.

Each field of `BodyStyle` is one row of the rule table in docs/corpus.md (formula, effect size, source);
`tests/test_corpus.py` measures each rule back from generated joints. Inputs are measured quantities
(`Anthropometry`) and gender, never β itself:

    ℓ = leg_length / L_REF                                  (relative leg length)
    H = clip(log(PI / PI_ref) / log 1.25, −2, 2)            (heaviness)

PI is the ponderal index, mass / height³, which a uniformly scaled body keeps, so H measures girth,
not size; PI_ref is the same body model's β = 0 body of the same gender, so H = 0 is that model's
average build and H = 1 is 25 % more mass than it at the same height.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from odoriko_core.data.corpus.anthropometry import Anthropometry

L_REF = 0.85  # m, hip-joint height of a 1.73 m adult
HIP_WIDTH_REF = 0.14  # m, between SMPL hip joint centres of an average adult


@dataclass(frozen=True)
class BodyStyle:
    female: bool
    leg_scale: float  # ℓ
    heaviness: float  # H
    cadence_scale: float  # R1: ℓ^−½ · (1 − 0.035 H)   (pendulum legs; heavy bodies step slower)
    amplitude_scale: float  # R2: 1 − 0.07 H   (joint excursions of gait and gestures)
    step_width: float  # R3: m, ankle-centre separation: hip_width · (0.75 + 0.3 max(H, 0))
    ml_sway: float  # R4: m, lateral pelvis shift over the stance foot
    hip_ellipse: float  # R5: × pelvic tilt / loading-response knee / obliquity amplitudes
    arm_swing_scale: float  # R6: × arm swing amplitude
    arm_clearance_deg: float  # R7: minimum shoulder abduction that keeps the hanging arm off the torso
    jump_scale: float  # R8: × jump height and length: ℓ · (1 − 0.2 H) · (0.8 if female)
    tempo_scale: float  # R9: × speed of non-periodic actions: (1 − 0.06 H)
    dance_hip_scale: float  # R10: × hip sway / bounce amplitude in dance
    idle_sway_scale: float  # R11: × postural sway and weight-shift amplitude when idle: 1 − 0.2 H
    anthropometry: Anthropometry


def body_style(anthropometry: Anthropometry, *, gender: str, reference: Anthropometry) -> BodyStyle:
    """The rules applied to one body; `reference` is the average (β = 0) body of its model and gender."""
    a = anthropometry
    female = gender == "female"
    leg = a.leg_length / L_REF
    heavy = float(np.clip(np.log(a.ponderal_index / reference.ponderal_index) / np.log(1.25), -2.0, 2.0))
    heavy_only = max(heavy, 0.0)
    # The hanging arm (from the shoulder joint, length ≈ upper arm + forearm) must clear the torso's
    # half-width plus ~3 cm of arm soft tissue.
    arm = a.upper_arm_length + a.forearm_length
    clearance = np.degrees(np.arcsin(np.clip((a.torso_half_width + 0.03 - a.shoulder_offset) / arm, 0.0, 0.7)))
    return BodyStyle(
        female=female,
        leg_scale=leg,
        heaviness=heavy,
        cadence_scale=leg**-0.5 * (1.0 - 0.035 * heavy),
        amplitude_scale=1.0 - 0.07 * heavy,
        step_width=a.hip_width * (0.75 + 0.3 * heavy_only),
        ml_sway=0.02 * (a.hip_width / HIP_WIDTH_REF) * (1.6 if female else 1.0) * (1.0 + 0.15 * heavy_only),
        hip_ellipse=1.9 if female else 1.0,
        arm_swing_scale=(1.1 if not female else 1.0) * (1.0 - 0.15 * heavy_only),
        arm_clearance_deg=float(clearance) + 4.0,
        jump_scale=max(leg * (1.0 - 0.2 * heavy) * (0.8 if female else 1.0), 0.3),
        tempo_scale=1.0 - 0.06 * heavy,
        dance_hip_scale=1.5 if female else 1.0,
        idle_sway_scale=1.0 - 0.2 * heavy,
        anthropometry=a,
    )
