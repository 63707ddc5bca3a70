"""Body measurements the shape rules read: everything comes from the shaped rest mesh and its joints.

Shape enters the corpus only through these numbers, never through β directly, so the rules mean the
same for the bundled body and for real SMPL files whose β directions differ.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from odoriko_core.data.corpus.anatomy import J
from odoriko_core.data.corpus.rig import Rig

BODY_DENSITY = 1000.0  # kg/m³; whole-body density is 1.01–1.07 lean, ≈0.95 obese (Siri 1956)


@dataclass(frozen=True)
class Anthropometry:
    height: float  # m, crown to sole
    leg_length: float  # m, hip joint centre to the floor (mean of both sides)
    thigh_length: float
    shank_length: float
    ankle_height: float
    hip_width: float  # m, between hip joint centres
    shoulder_width: float  # m, between shoulder joint centres
    upper_arm_length: float
    forearm_length: float
    mass: float  # kg, mesh volume × density
    bmi: float  # kg/m²
    ponderal_index: float  # kg/m³, mass / height³: heaviness independent of overall size
    thigh_half_width: float  # m, mid-thigh
    torso_half_width: float  # m, widest point of the pelvis/abdomen below the chest
    shoulder_offset: float  # m, shoulder joint centre from the midline


def _mesh_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    a, b, c = vertices[faces[:, 0]], vertices[faces[:, 1]], vertices[faces[:, 2]]
    return abs(float(np.einsum("fi,fi->", a, np.cross(b, c)))) / 6.0


def measure(rig: Rig) -> Anthropometry:
    v, j = rig.vertices, rig.joints
    floor = rig.floor_y
    height = float(v[:, 1].max() - floor)
    sides = ((J["left_hip"], J["left_knee"], J["left_ankle"]), (J["right_hip"], J["right_knee"], J["right_ankle"]))
    leg = np.mean([j[hip, 1] - floor for hip, _, _ in sides])
    thigh = np.mean([np.linalg.norm(j[knee] - j[hip]) for hip, knee, _ in sides])
    shank = np.mean([np.linalg.norm(j[ankle] - j[knee]) for _, knee, ankle in sides])
    mid_thigh = 0.5 * (j[J["left_hip"], 1] + j[J["left_knee"], 1])
    thigh_ring = v[(rig.dominant_joint == J["left_hip"]) & (np.abs(v[:, 1] - mid_thigh) < 0.03)]
    torso = v[
        np.isin(rig.dominant_joint, (J["pelvis"], J["spine1"], J["spine2"]))
        & (v[:, 1] > j[J["left_hip"], 1])
        & (v[:, 1] < j[J["spine3"], 1])
    ]
    volume = _mesh_volume(v, rig.faces)
    mass = BODY_DENSITY * volume
    return Anthropometry(
        height=height,
        leg_length=float(leg),
        thigh_length=float(thigh),
        shank_length=float(shank),
        ankle_height=float(np.mean([j[ankle, 1] - floor for _, _, ankle in sides])),
        hip_width=float(np.linalg.norm(j[J["left_hip"]] - j[J["right_hip"]])),
        shoulder_width=float(np.linalg.norm(j[J["left_shoulder"]] - j[J["right_shoulder"]])),
        upper_arm_length=float(np.linalg.norm(j[J["left_elbow"]] - j[J["left_shoulder"]])),
        forearm_length=float(np.linalg.norm(j[J["left_wrist"]] - j[J["left_elbow"]])),
        mass=mass,
        bmi=mass / height**2,
        ponderal_index=mass / height**3,
        thigh_half_width=float(np.ptp(thigh_ring[:, 0]) / 2) if len(thigh_ring) else 0.0,
        torso_half_width=float(np.abs(torso[:, 0]).max()) if len(torso) else 0.0,
        shoulder_offset=float(abs(j[J["left_shoulder"], 0] - j[J["pelvis"], 0])),
    )
