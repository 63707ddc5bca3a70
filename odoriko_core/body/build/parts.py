"""The body's primitives: torso loft, limbs and trunk, each a `Part` with its bone."""

from __future__ import annotations

import dataclasses

import numpy as np

from odoriko_core.body.build.constants import CROTCH_DROP
from odoriko_core.body.build.dims import Controls, Dims
from odoriko_core.body.build.joints import design_joints
from odoriko_core.body.build.primitives import (
    Cone,
    Ellipsoid,
    Loft,
    Part,
    RoundBox,
    mirror_shape,
    rot_y,
    rot_z,
    scale_shape,
)


def torso_loft(dims: Dims, ctl: Controls, j: np.ndarray) -> Loft:
    """Torso sections at heights tied to the joints, widened and deepened by the shape controls.

    Runs in unscaled coordinates; the size control scales the whole body afterwards.
    """
    hip_y, pelvis_y, spine1_y, spine2_y, spine3_y = j[1, 1], j[0, 1], j[3, 1], j[6, 1], j[9, 1]
    neck_y, shoulder_y = j[12, 1], j[16, 1]
    ys = np.array(
        [
            hip_y - CROTCH_DROP,  # crotch: the bottom plane
            hip_y - 0.020,  # buttocks
            hip_y + 0.045,  # hips
            pelvis_y + 0.045,  # iliac crest
            spine1_y + 0.015,  # waist
            spine2_y,  # lower chest
            spine3_y + 0.040,  # chest
            shoulder_y - 0.055,  # armpit
            shoulder_y + 0.015,  # shoulder base
            neck_y + 0.020,  # neck base: the top plane
        ]
    )
    g = ctl.girth
    a = np.array([dims.torso_a[0] * 0.9, *dims.torso_a]) * g
    front = np.array([dims.torso_front[0] * 0.85, *dims.torso_front]) * g
    back = np.array([dims.torso_back[0] * 0.8, *dims.torso_back]) * g
    # shoulders and hips widen the sections near them; chest and belly deepen theirs
    a = a + ctl.shoulders * np.array([0, 0, 0, 0, 0, 0.1, 0.6, 1.0, 1.0, 0.3])
    a = a + ctl.hips * np.array([0.7, 1.0, 1.0, 0.6, 0.2, 0, 0, 0, 0, 0])
    a = a + ctl.belly * np.array([0, 0, 0, 0.15, 0.35, 0.25, 0.0, 0, 0, 0])
    chest = ctl.chest - 1.0
    front = front * (1.0 + chest * np.array([0, 0, 0, 0, 0, 0.6, 1.0, 0.9, 0.5, 0]))
    back = back * (1.0 + 0.5 * chest * np.array([0, 0, 0, 0, 0, 0.6, 1.0, 0.9, 0.5, 0]))
    front = front + ctl.belly * np.array([0, 0, 0.35, 0.85, 1.0, 0.55, 0.0, 0, 0, 0])
    zc = np.array([-0.005, -0.008, -0.004, 0.004, 0.010, 0.006, -0.004, -0.014, -0.020, -0.024])
    return Loft(ys, a, front, back, zc)


def limb_parts(dims: Dims, ctl: Controls, j: np.ndarray) -> list[Part]:
    """Left leg, foot, arm and hand primitives (unscaled); the right side mirrors them."""
    g, gh = ctl.girth, ctl.girth**0.25  # hands and feet thicken a little with weight
    hip, knee, ankle, ball = j[1], j[4], j[7], j[10]
    shoulder, elbow, wrist, hand = j[16], j[18], j[20], j[22]
    sole = ankle[1] - dims.ankle_height
    t0, t1, t2 = (r * g for r in dims.thigh_r)
    c0, c1 = (r * g for r in dims.calf_r)
    a0, a1, a2, a3, a4 = (r * g for r in dims.arm_r)
    # The leg: one tube of four cones (hip, mid-thigh, knee, calf, ankle), a kneecap and the malleoli.
    mid_thigh = hip + 0.45 * (knee - hip)
    calf = knee + 0.30 * (ankle - knee) + (0.0, 0.0, -0.014)  # the calf bulges backwards
    kneecap = Ellipsoid(knee + (0.0, 0.004, 0.024), np.array([0.7, 0.78, 0.62]) * t2)
    parts = [
        Part("thigh_upper", Cone(hip, mid_thigh, t0, t1), "leg", 1, 0.021, tube="leg"),
        Part("thigh_lower", Cone(mid_thigh, knee, t1, t2), "leg", 1, 0.019, tube="leg"),
        Part("calf", Cone(knee, calf, t2, c0), "leg", 1, 0.018, tube="leg"),
        Part("shin", Cone(calf, ankle, c0, c1), "leg", 1, 0.016, tube="leg"),
        Part("kneecap", kneecap, "leg", 1, 0.016),
        Part("ankle", Ellipsoid(ankle, np.array([c1 * 1.1, c1 * 1.15, c1 * 1.05])), "leg", 1, 0.013),
    ]
    # The foot: heel and midfoot ellipsoids and a toe box, united and then cut flat by the sole.
    fw = dims.foot_half_width * gh
    heel_z = ankle[2] - dims.heel_back
    toe_z = ball[2] + dims.toe_length
    toe_out = rot_y(0.10)  # feet point forward, turned out by ~6 degrees
    heel = Ellipsoid(np.array([ankle[0], sole + 0.036, heel_z + 0.036]), np.array([0.74 * fw, 0.04, 0.042]))
    midfoot_centre = np.array([ankle[0] + 0.006, sole + 0.028, 0.5 * (heel_z + ball[2]) + 0.010])
    midfoot_axes = np.array([0.92 * fw, 0.042, 0.5 * (ball[2] - heel_z) + 0.010])
    toes_centre = np.array([ball[0] + 0.004, sole + 0.016, 0.5 * (ball[2] + toe_z) - 0.002])
    toes_half = np.array([fw - 0.013, 0.002, 0.5 * (toe_z - ball[2]) - 0.001])
    parts += [
        Part("heel", heel, "leg", 1, 0.012, foot=True),
        Part("midfoot", Ellipsoid(midfoot_centre, midfoot_axes, toe_out), "leg", 1, 0.013, foot=True),
        Part("toes", RoundBox(toes_centre, toes_half, 0.014, toe_out), "leg", 1, 0.010, foot=True),
    ]
    # The arm: a deltoid cap and two cones each for the upper arm and the forearm.
    mid_arm = shoulder + 0.45 * (elbow - shoulder)
    fore = elbow + 0.30 * (wrist - elbow)
    deltoid = Ellipsoid(shoulder + (0.004, 0.006, 0.0), np.array([1.35, 1.12, 1.1]) * a0)
    parts += [
        Part("deltoid", deltoid, "arm", 1, 0.017),
        Part("upper_arm", Cone(shoulder, mid_arm, a0, a1), "arm", 1, 0.017, tube="arm"),
        Part("upper_arm_lower", Cone(mid_arm, elbow, a1, a2), "arm", 1, 0.016, tube="arm"),
        Part("forearm_upper", Cone(elbow, fore, a2, a3), "arm", 1, 0.015, tube="arm"),
        Part("forearm", Cone(fore, wrist, a3, a4), "arm", 1, 0.013, tube="arm"),
    ]
    # A mitten: palm box, finger ellipsoid curled slightly down (palms face -y), thumb forward (+z).
    hw, ht = dims.hand_half_width * gh, dims.hand_half_thickness * gh
    rounding = 0.75 * ht
    palm_half = np.array([0.5 * dims.palm + 0.004 - rounding, ht - rounding, 0.92 * hw - rounding])
    palm = RoundBox(wrist + (0.5 * dims.palm, -0.002, 0.0), palm_half, rounding)
    finger_axes = np.array([0.5 * dims.finger + 0.012, 0.76 * ht, 0.96 * hw])
    fingers = Ellipsoid(hand + (0.5 * dims.finger - 0.014, -0.006, -0.002), finger_axes, rot_z(-0.12))
    thumb = Cone(wrist + (0.030, -0.006, 0.55 * hw), wrist + (0.078, -0.016, 1.45 * hw), 0.72 * ht, 0.62 * ht)
    parts += [
        Part("palm", palm, "arm", 1, 0.009),
        Part("fingers", fingers, "arm", 1, 0.008),
        Part("thumb", thumb, "thumb", 1, 0.007),
    ]
    return parts


def trunk_parts(dims: Dims, ctl: Controls, j: np.ndarray) -> list[Part]:
    """Torso, shoulder girdle, neck and head (unscaled)."""
    g = ctl.girth
    neck, head, shoulder = j[12], j[15], j[16]
    h = ctl.head
    skull = head + (0.0, -0.020, -0.01)  # the head scales about this point, at the top of the neck

    def head_point(offset: tuple[float, float, float]) -> np.ndarray:
        return skull + h * (np.asarray(offset) - (0.0, -0.020, -0.01))

    cx, cy, cz = (v * h for v in dims.head)
    cranium = Ellipsoid(head_point((0.0, 0.100, -0.015)), np.array([cx, cy, cz]))
    jaw = Ellipsoid(head_point((0.0, 0.030, 0.020)), np.array([0.80 * cx, 0.58 * cy, 0.70 * cz]))
    chin = Ellipsoid(head_point((0.0, -0.010, 0.058)), np.array([0.026, 0.022, 0.024]) * h)
    nose = Cone(head_point((0.0, 0.082, 0.080)), head_point((0.0, 0.062, 0.092)), 0.007 * h, 0.010 * h)
    ear = Ellipsoid(head_point((0.073, 0.080, -0.018)), np.array([0.010, 0.028, 0.018]) * h, rot_z(0.15))
    neck_r = tuple(r * g**0.5 for r in dims.neck_r)
    neck_cone = Cone(neck + (0.0, -0.040, -0.020), head + (0.0, 0.010, -0.022), *neck_r)
    girdle_medial = np.array([0.045, neck[1] - 0.030, -0.028])
    girdle = Cone(girdle_medial, shoulder + (-0.010, 0.030, 0.002), 0.046 * g, 0.036 * g)
    parts = [
        Part("torso", torso_loft(dims, ctl, j), "trunk", 0, 0.022),
        Part("girdle", girdle, "trunk", 1, 0.017),  # trapezius and clavicle: neck base to shoulder top
        Part("neck", neck_cone, "neck", 0, 0.015),
        Part("cranium", cranium, "head", 0, 0.014),
        Part("jaw", jaw, "head", 0, 0.012),
        Part("chin", chin, "head", 0, 0.010),
        Part("nose", nose, "head", 0, 0.007),
        Part("ear", ear, "head", 1, 0.008),
    ]
    return parts


def body_parts(dims: Dims, ctl: Controls) -> list[Part]:
    """All primitives of a body, in a fixed order (the same for every dims and controls)."""
    unscaled = dataclasses.replace(ctl, size=1.0)
    j = design_joints(dims, unscaled)
    parts: list[Part] = []
    for part in trunk_parts(dims, unscaled, j) + limb_parts(dims, unscaled, j):
        parts.append(part)
        if part.side == 1:
            mirrored = mirror_shape(part.shape)
            tube = f"{part.tube}_r" if part.tube else ""
            parts.append(dataclasses.replace(part, name=f"{part.name}_r", shape=mirrored, side=-1, tube=tube))
    pelvis = j[0]
    return [dataclasses.replace(p, shape=scale_shape(p.shape, pelvis, ctl.size)) for p in parts]
