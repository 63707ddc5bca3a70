"""Design tables: the body dimensions of each gender and the ten shape controls, one per β."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class Dims:
    """Body dimensions at β = 0 (metres). Defaults are the male body; `FEMALE_DIMS` overrides them.

    Lengths run along bones; `*_r` are limb radii; torso sections are (half-width, front depth, back
    depth) at named heights. The pelvis joint sits at `pelvis_y` for every body, as in SMPL.
    """

    pelvis_y: float = -0.22
    hip_drop: float = 0.085
    hip_half: float = 0.080
    knee_half: float = 0.102
    ankle_half: float = 0.099
    thigh: float = 0.390
    shin: float = 0.410
    ankle_height: float = 0.075
    foot_forward: float = 0.125  # ankle -> ball of the foot (z)
    toe_length: float = 0.058  # ball -> toe tip
    heel_back: float = 0.072  # ankle -> back of the heel
    foot_half_width: float = 0.046
    spine: tuple[float, float, float, float] = (0.110, 0.130, 0.060, 0.205)  # pelvis->spine1->2->3->neck
    neck_length: float = 0.095
    collar_half: float = 0.075
    collar_drop: float = 0.100  # collar joints below the neck joint
    shoulder_half: float = 0.180
    shoulder_drop: float = 0.055
    upper_arm: float = 0.280
    forearm: float = 0.255
    palm: float = 0.085  # wrist -> hand joint (knuckles)
    finger: float = 0.095  # hand joint -> mitten tip
    hand_half_width: float = 0.042
    hand_half_thickness: float = 0.017
    thigh_r: tuple[float, float, float] = (0.084, 0.066, 0.050)  # top, mid, knee
    calf_r: tuple[float, float] = (0.055, 0.032)  # calf, ankle
    # shoulder, mid upper arm, elbow, forearm bulge, wrist
    arm_r: tuple[float, float, float, float, float] = (0.051, 0.048, 0.039, 0.043, 0.027)
    neck_r: tuple[float, float] = (0.060, 0.051)
    head: tuple[float, float, float] = (0.076, 0.104, 0.097)  # cranium half-axes x, y, z
    # torso sections: buttock, hip, iliac crest, waist, lower chest, chest, armpit, shoulder, neck base
    torso_a: tuple[float, ...] = (0.160, 0.163, 0.155, 0.147, 0.158, 0.170, 0.176, 0.165, 0.085)
    torso_front: tuple[float, ...] = (0.084, 0.090, 0.094, 0.094, 0.104, 0.117, 0.106, 0.080, 0.052)
    torso_back: tuple[float, ...] = (0.114, 0.106, 0.088, 0.080, 0.088, 0.099, 0.101, 0.088, 0.060)
    breast: float = 0.0  # breast bump height (m)


FEMALE_DIMS = Dims(
    hip_drop=0.080,
    hip_half=0.086,
    knee_half=0.098,
    ankle_half=0.092,
    thigh=0.362,
    shin=0.380,
    ankle_height=0.068,
    foot_forward=0.114,
    toe_length=0.052,
    heel_back=0.064,
    foot_half_width=0.041,
    spine=(0.096, 0.116, 0.054, 0.184),
    neck_length=0.090,
    collar_half=0.064,
    collar_drop=0.094,
    shoulder_half=0.153,
    shoulder_drop=0.050,
    upper_arm=0.258,
    forearm=0.232,
    palm=0.076,
    finger=0.084,
    hand_half_width=0.036,
    hand_half_thickness=0.015,
    thigh_r=(0.090, 0.069, 0.048),
    calf_r=(0.052, 0.029),
    arm_r=(0.045, 0.042, 0.034, 0.036, 0.023),
    neck_r=(0.051, 0.044),
    head=(0.072, 0.100, 0.093),
    torso_a=(0.178, 0.176, 0.152, 0.126, 0.135, 0.143, 0.148, 0.137, 0.074),
    torso_front=(0.082, 0.085, 0.086, 0.080, 0.084, 0.089, 0.086, 0.066, 0.046),
    torso_back=(0.128, 0.116, 0.090, 0.074, 0.080, 0.086, 0.087, 0.077, 0.052),
    breast=0.040,
)


def average_dims(a: Dims, b: Dims) -> Dims:
    """The neutral body: the field-wise mean of the male and female dimensions."""
    values = {}
    for item in dataclasses.fields(Dims):
        x, y = getattr(a, item.name), getattr(b, item.name)
        values[item.name] = (
            tuple((p + q) / 2 for p, q in zip(x, y, strict=True)) if isinstance(x, tuple) else (x + y) / 2
        )
    return Dims(**values)


MALE_DIMS = Dims()
NEUTRAL_DIMS = average_dims(MALE_DIMS, FEMALE_DIMS)
GENDER_DIMS = {"male": MALE_DIMS, "female": FEMALE_DIMS, "neutral": NEUTRAL_DIMS}


@dataclass(frozen=True)
class BetaDirection:
    """One β: which shape control it drives and by how much per unit β."""

    name: str
    control: str
    per_unit: float
    meaning: str


BETA_DIRECTIONS: tuple[BetaDirection, ...] = (
    BetaDirection("size", "size", 0.045, "overall scale about the pelvis: height, bone lengths, girth"),
    BetaDirection("girth", "girth", 0.070, "weight: torso and limb radii (hands, feet, head barely)"),
    BetaDirection("legs", "legs", 0.045, "thigh and shin length; the feet move down"),
    BetaDirection("torso", "torso", 0.050, "pelvis-to-neck length; head and arms move up"),
    BetaDirection("shoulders", "shoulders", 0.012, "shoulder and upper-chest half-width (m per unit)"),
    BetaDirection("hips", "hips", 0.010, "hip and buttock half-width (m per unit), hip joints a little"),
    BetaDirection("arms", "arms", 0.045, "upper-arm and forearm length; the hands move out"),
    BetaDirection("chest", "chest", 0.080, "chest depth, front and back"),
    BetaDirection("belly", "belly", 0.012, "belly depth in front of the waist (m per unit)"),
    BetaDirection("head", "head", 0.050, "head size about the top of the neck"),
)
BETA_NAMES: tuple[str, ...] = tuple(direction.name for direction in BETA_DIRECTIONS)


@dataclass(frozen=True)
class Controls:
    """The ten shape controls; β = 0 is the default. Each β adds `per_unit * β` to one of them."""

    size: float = 1.0
    girth: float = 1.0
    legs: float = 1.0
    torso: float = 1.0
    shoulders: float = 0.0
    hips: float = 0.0
    arms: float = 1.0
    chest: float = 1.0
    belly: float = 0.0
    head: float = 1.0


def controls_for(betas: Sequence[float]) -> Controls:
    """Controls of a β vector; linear in β by construction."""
    values = {item.name: getattr(Controls(), item.name) for item in dataclasses.fields(Controls)}
    for direction, beta in zip(BETA_DIRECTIONS, betas, strict=True):
        values[direction.control] += direction.per_unit * float(beta)
    return Controls(**values)
