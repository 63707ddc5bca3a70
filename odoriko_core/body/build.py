"""Build the bundled procedural body: three SMPL-layout files (male, female, neutral) from a script.

SMPL's licence forbids redistributing its files, so the project ships its own body in exactly SMPL's
layout and the same smplx LBS code path poses both. Everything here is deterministic (no randomness):
rebuilding gives byte-identical files with the same libraries and BLAS kernels, and on another machine
the same numbers up to their last bits.

Pipeline:

1. *Design*: a table of body dimensions per gender (`Dims`) plus ten shape controls, one per β
   (`Controls`), give the 24 joints and a list of SDF primitives (tapered capsules, ellipsoids, rounded
   boxes and one lofted torso).
2. *Mesh*: the neutral body's smooth-union signed distance is sampled on a grid and meshed with marching
   cubes; the left half is cut off at x = 0, decimated to a size field, mirrored and relaxed onto the
   surface. The mesh is exactly left/right symmetric and is the one topology of all three genders.
3. *Deform*: each vertex keeps its local coordinates in every primitive (axial position, offset in
   units of the radius); re-evaluating the primitives for other dimensions moves it. Gender templates
   are this map to the male/female dimensions; each β direction is its central difference per unit.
4. *Rig*: skinning weights from per-primitive bone rules, smoothed and pruned; a J_regressor solved so
   the joints are non-negative vertex averages that land on the designed joints.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import heapq
import io
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.interpolate
import scipy.optimize
import scipy.sparse
from skimage.measure import marching_cubes

from odoriko_core.skeleton import LEFT_RIGHT_PAIRS, SMPL_JOINT_NAMES, SMPL_PARENTS

BODY_MODEL_ID = "odoriko-procedural-v1"
GENDER_FILES = {"male": "SMPL_MALE.npz", "female": "SMPL_FEMALE.npz", "neutral": "SMPL_NEUTRAL.npz"}
NUM_JOINTS = len(SMPL_JOINT_NAMES)
NUM_BETAS = 10
NUM_POSE_BASIS = (NUM_JOINTS - 1) * 9
ROOT_PARENT = 4294967295  # SMPL stores the root's parent as 2**32 - 1
LANDMARK_NAMES: tuple[str, ...] = (
    "nose", "reye", "leye", "rear", "lear",
    "LBigToe", "LSmallToe", "LHeel", "RBigToe", "RSmallToe", "RHeel",
    "lthumb", "lindex", "lmiddle", "lring", "lpinky", "rthumb", "rindex", "rmiddle", "rring", "rpinky",
)  # fmt: skip

BLEND = 0.010  # smooth-union radius (m): the fillet where primitives meet
TUBE_BLEND = 0.003  # much tighter union of a limb's chained cones: no bulge where they join
DEFORM_TEMPERATURE = 0.010  # softness of the primitive ownership that carries vertices along
LABEL_TEMPERATURE = 0.006  # sharper ownership that picks a vertex's skinning rule
GRID_STEP = 0.0095  # marching-cubes voxel (m); the decimation then coarsens to each part's edge length
EDGE_SCALE = 1.22  # scales every part's target edge length: sets the vertex count (~8k)
MIRROR = np.array([-1.0, 1.0, 1.0])
CROTCH_DROP = 0.075  # the torso's bottom plane (the crotch) below the hip joints, before scaling


# --------------------------------------------------------------------------------------------------
# Design tables
# --------------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------------
# Skeleton
# --------------------------------------------------------------------------------------------------


def design_joints(dims: Dims, ctl: Controls) -> np.ndarray:
    """The 24 SMPL joints (T-pose, y up, facing +z, left = +x) for dimensions and controls."""
    j = np.zeros((NUM_JOINTS, 3))
    girth = ctl.girth - 1.0
    # Heavier legs spread a little so the inner thighs keep their gap, and a heavier chest pushes the
    # arms out; wider hips move the hip joints a little.
    shoulder_x = dims.shoulder_half + ctl.shoulders + 0.6 * girth * dims.torso_a[6]
    hip_x = dims.hip_half + 0.25 * ctl.hips + 0.35 * girth * dims.thigh_r[0]
    knee_x = dims.knee_half + 0.15 * ctl.hips + 0.9 * girth * dims.thigh_r[1]
    ankle_x = dims.ankle_half + 0.1 * ctl.hips + 0.9 * girth * dims.calf_r[0]
    pelvis = np.array([0.0, dims.pelvis_y, 0.0])
    j[0] = pelvis
    spine = [length * ctl.torso for length in dims.spine]
    j[3] = pelvis + (0.0, spine[0], -0.015)
    j[6] = j[3] + (0.0, spine[1], 0.005)
    j[9] = j[6] + (0.0, spine[2], 0.005)
    j[12] = j[9] + (0.0, spine[3], -0.015)
    j[15] = j[12] + (0.0, dims.neck_length, 0.035)
    for side, (hip, knee, ankle, foot, collar, shoulder, elbow, wrist, hand) in (
        (1.0, (1, 4, 7, 10, 13, 16, 18, 20, 22)),
        (-1.0, (2, 5, 8, 11, 14, 17, 19, 21, 23)),
    ):
        j[hip] = pelvis + (side * hip_x, -dims.hip_drop, 0.0)
        j[knee] = (side * knee_x, j[hip, 1] - dims.thigh * ctl.legs, 0.010)
        j[ankle] = (side * ankle_x, j[knee, 1] - dims.shin * ctl.legs, -0.020)
        sole = j[ankle, 1] - dims.ankle_height
        j[foot] = (side * (ankle_x + 0.012), sole + 0.026, -0.020 + dims.foot_forward)
        j[collar] = (side * (dims.collar_half + 0.4 * ctl.shoulders), j[12, 1] - dims.collar_drop, -0.010)
        j[shoulder] = (side * shoulder_x, j[12, 1] - dims.shoulder_drop, -0.020)
        j[elbow] = j[shoulder] + (side * dims.upper_arm * ctl.arms, -0.006, -0.012)
        j[wrist] = j[elbow] + (side * dims.forearm * ctl.arms, 0.004, 0.0)
        j[hand] = j[wrist] + (side * dims.palm, -0.004, 0.0)
    return scale_about(j, pelvis, ctl.size)


def scale_about(points: np.ndarray, centre: np.ndarray, factor: float) -> np.ndarray:
    """Uniform scaling about a point; the size control applies it to every position and radius."""
    return centre + factor * (np.asarray(points, dtype=np.float64) - centre)


def sole_height(dims: Dims, ctl: Controls, joints: np.ndarray) -> float:
    """y of the flat foot sole: the ankle height below the ankle joint."""
    return float(joints[7, 1] - dims.ankle_height * ctl.size)


# --------------------------------------------------------------------------------------------------
# Primitives: signed distance, bounding box, local coordinates and their re-embedding
# --------------------------------------------------------------------------------------------------


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The minimal rotation taking unit vector a onto unit vector b (Rodrigues)."""
    v = np.cross(a, b)
    c = float(np.dot(a, b))
    s = float(np.linalg.norm(v))
    if s < 1e-12:
        return np.eye(3)
    k = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]]) / s
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def rot_y(angle: float) -> np.ndarray:
    """Rotation about y (turns the feet out)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle: float) -> np.ndarray:
    """Rotation about z (curls the mitten, tilts the ears)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Cone:
    """A tapered capsule ("round cone") from a (radius ra) to b (radius rb): limbs and the neck."""

    a: np.ndarray
    b: np.ndarray
    ra: float
    rb: float

    def sdf(self, p: np.ndarray) -> np.ndarray:
        # Inigo Quilez's exact round-cone distance, vectorised.
        ba = self.b - self.a
        l2 = float(ba @ ba)
        rr = self.ra - self.rb
        a2 = l2 - rr * rr
        pa = p - self.a
        y = pa @ ba
        z = y - l2
        x2 = np.sum((pa * l2 - y[:, None] * ba) ** 2, axis=1)
        y2 = y * y * l2
        z2 = z * z * l2
        k = np.sign(rr) * rr * rr * x2
        far = np.sign(z) * a2 * z2 > k
        near = np.sign(y) * a2 * y2 < k
        side = (np.sqrt(np.maximum(x2 * a2 / l2, 0.0)) + y * rr) / l2 - self.ra
        cap_a = np.sqrt(x2 + y2) / l2 - self.ra
        cap_b = np.sqrt(x2 + z2) / l2 - self.rb
        return np.where(far, cap_b, np.where(near, cap_a, side))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        r = max(self.ra, self.rb)
        return np.minimum(self.a, self.b) - r, np.maximum(self.a, self.b) + r

    def local(self, p: np.ndarray) -> np.ndarray:
        """(u, offset / radius): axial fraction clamped to [0, 1] and the offset from that axis point."""
        ba = self.b - self.a
        u = np.clip(((p - self.a) @ ba) / float(ba @ ba), 0.0, 1.0)
        offset = p - (self.a + u[:, None] * ba)
        radius = self.ra + (self.rb - self.ra) * u
        return np.concatenate([u[:, None], offset / radius[:, None]], axis=1)

    def embed(self, local: np.ndarray, rest: Cone) -> np.ndarray:
        """Place local coordinates taken in `rest` on this cone: same axial fraction, rotated offset."""
        u = local[:, 0]
        d0 = (rest.b - rest.a) / np.linalg.norm(rest.b - rest.a)
        d1 = (self.b - self.a) / np.linalg.norm(self.b - self.a)
        radius = self.ra + (self.rb - self.ra) * u
        offset = (local[:, 1:] @ rotation_between(d0, d1).T) * radius[:, None]
        return self.a + u[:, None] * (self.b - self.a) + offset


@dataclass(frozen=True)
class Ellipsoid:
    """An ellipsoid with half-axes `axes` in the frame `rot` (columns = local axes): head, heel, deltoid."""

    centre: np.ndarray
    axes: np.ndarray
    rot: np.ndarray = field(default_factory=lambda: np.eye(3))

    def sdf(self, p: np.ndarray) -> np.ndarray:
        q = (p - self.centre) @ self.rot
        k0 = np.linalg.norm(q / self.axes, axis=1)
        k1 = np.maximum(np.linalg.norm(q / self.axes**2, axis=1), 1e-12)
        return k0 * (k0 - 1.0) / k1

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        extent = np.abs(self.rot) @ self.axes
        return self.centre - extent, self.centre + extent

    def local(self, p: np.ndarray) -> np.ndarray:
        return ((p - self.centre) @ self.rot) / self.axes

    def embed(self, local: np.ndarray, rest: Ellipsoid) -> np.ndarray:
        return self.centre + (local * self.axes) @ self.rot.T


@dataclass(frozen=True)
class RoundBox:
    """A box with rounded edges (half extents `half`, rounding `radius`): mitten hands and toes."""

    centre: np.ndarray
    half: np.ndarray
    radius: float
    rot: np.ndarray = field(default_factory=lambda: np.eye(3))

    def sdf(self, p: np.ndarray) -> np.ndarray:
        q = np.abs((p - self.centre) @ self.rot) - self.half
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
        return outside + np.minimum(np.max(q, axis=1), 0.0) - self.radius

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        extent = np.abs(self.rot) @ (self.half + self.radius)
        return self.centre - extent, self.centre + extent

    def local(self, p: np.ndarray) -> np.ndarray:
        return ((p - self.centre) @ self.rot) / (self.half + self.radius)

    def embed(self, local: np.ndarray, rest: RoundBox) -> np.ndarray:
        return self.centre + (local * (self.half + self.radius)) @ self.rot.T


@dataclass(frozen=True)
class Loft:
    """The torso: elliptical sections (half-width a, front depth, back depth, centre z) stacked in y.

    Sections are interpolated monotonically (PCHIP) so the outline has no overshoot; the ends are
    closed by planes rounded with `cap`.
    """

    ys: np.ndarray
    a: np.ndarray
    front: np.ndarray
    back: np.ndarray
    zc: np.ndarray
    cap: float = 0.03

    @functools.cached_property
    def _curves(self) -> scipy.interpolate.PchipInterpolator:
        values = np.stack([self.a, self.front, self.back, self.zc], axis=1)
        return scipy.interpolate.PchipInterpolator(self.ys, values)

    def profile(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        values = self._curves(np.clip(y, self.ys[0], self.ys[-1]))
        return values[:, 0], values[:, 1], values[:, 2], values[:, 3]

    def sdf(self, p: np.ndarray) -> np.ndarray:
        a, front, back, zc = self.profile(p[:, 1])
        dz = p[:, 2] - zc
        b = np.where(dz > 0.0, front, back)
        k0 = np.sqrt((p[:, 0] / a) ** 2 + (dz / b) ** 2)
        k1 = np.maximum(np.sqrt((p[:, 0] / a**2) ** 2 + (dz / b**2) ** 2), 1e-12)
        side = k0 * (k0 - 1.0) / k1
        ends = np.maximum(self.ys[0] - p[:, 1], p[:, 1] - self.ys[-1])
        return smooth_max(side, ends, self.cap)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        a, depth = float(np.max(self.a)), float(np.max(np.maximum(self.front, self.back)))
        zc = float(np.mean(self.zc))
        return np.array([-a, self.ys[0], zc - depth]), np.array([a, self.ys[-1], zc + depth])

    def local(self, p: np.ndarray) -> np.ndarray:
        """(section coordinate, x / a, (z - zc) / depth, overshoot beyond the end sections / end width)."""
        y = p[:, 1]
        t = np.interp(y, self.ys, np.arange(len(self.ys), dtype=np.float64))
        a, front, back, zc = self.profile(y)
        dz = p[:, 2] - zc
        beyond = np.where(y < self.ys[0], y - self.ys[0], np.where(y > self.ys[-1], y - self.ys[-1], 0.0))
        end_a = np.where(y < self.ys[0], self.a[0], self.a[-1])
        return np.stack([t, p[:, 0] / a, dz / np.where(dz > 0.0, front, back), beyond / end_a], axis=1)

    def embed(self, local: np.ndarray, rest: Loft) -> np.ndarray:
        t, beyond = local[:, 0], local[:, 3]
        y = np.interp(t, np.arange(len(self.ys), dtype=np.float64), self.ys)
        a, front, back, zc = self.profile(y)
        end_a = np.where(beyond < 0.0, self.a[0], self.a[-1])
        z = zc + local[:, 2] * np.where(local[:, 2] > 0.0, front, back)
        return np.stack([local[:, 1] * a, y + beyond * end_a, z], axis=1)


Shape = Cone | Ellipsoid | RoundBox | Loft


def ramp(t: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Smoothstep from 0 at `lo` to 1 at `hi` (constant outside): the blend of every transition."""
    s = np.clip((t - lo) / (hi - lo), 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


def smooth_max(a: np.ndarray, b: np.ndarray, k: float) -> np.ndarray:
    """Log-sum-exp smooth maximum (a rounded intersection of radius ~k)."""
    return k * np.logaddexp(a / k, b / k)


def mirror_shape(shape: Shape) -> Shape:
    """The same primitive reflected through x = 0."""
    m = np.diag(MIRROR)
    if isinstance(shape, Cone):
        return Cone(shape.a * MIRROR, shape.b * MIRROR, shape.ra, shape.rb)
    if isinstance(shape, Ellipsoid):
        return Ellipsoid(shape.centre * MIRROR, shape.axes, m @ shape.rot)
    if isinstance(shape, RoundBox):
        return RoundBox(shape.centre * MIRROR, shape.half, shape.radius, m @ shape.rot)
    raise ValueError("the torso loft is symmetric; it is never mirrored")


def scale_shape(shape: Shape, centre: np.ndarray, s: float) -> Shape:
    """Uniform scaling of a primitive about a point (the size control)."""
    if isinstance(shape, Cone):
        a, b = scale_about(shape.a, centre, s), scale_about(shape.b, centre, s)
        return Cone(a, b, shape.ra * s, shape.rb * s)
    if isinstance(shape, Ellipsoid):
        return Ellipsoid(scale_about(shape.centre, centre, s), shape.axes * s, shape.rot)
    if isinstance(shape, RoundBox):
        return RoundBox(scale_about(shape.centre, centre, s), shape.half * s, shape.radius * s, shape.rot)
    return Loft(
        centre[1] + s * (shape.ys - centre[1]),
        shape.a * s,
        shape.front * s,
        shape.back * s,
        centre[2] + s * (shape.zc - centre[2]),
        shape.cap * s,
    )


@dataclass(frozen=True)
class Part:
    """A named primitive with what the rest of the pipeline needs to know about it.

    `rule` names the skinning rule of the vertices it owns, `side` is +1 left / -1 right / 0 centre,
    `edge` is the target edge length of the mesh on it, `foot` marks primitives cut by the sole and
    `tube` names the chain of cones (one limb) that is united tightly before the body's soft union.
    """

    name: str
    shape: Shape
    rule: str
    side: int
    edge: float
    foot: bool = False
    tube: str = ""


# --------------------------------------------------------------------------------------------------
# The body's primitives
# --------------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------------
# Signed distance of the whole body
# --------------------------------------------------------------------------------------------------


def part_distances(parts: Sequence[Part], points: np.ndarray, margin: float = 6 * BLEND) -> np.ndarray:
    """(N, P) signed distance of each point to each primitive; +inf where a point is far from its box."""
    out = np.full((len(points), len(parts)), np.inf)
    for index, part in enumerate(parts):
        lo, hi = part.shape.bounds()
        inside = np.all((points >= lo - margin) & (points <= hi + margin), axis=1)
        if np.any(inside):
            out[inside, index] = part.shape.sdf(points[inside])
    return out


class _Union:
    """Accumulates the body's smooth union: each limb's cones united tightly (`TUBE_BLEND`), the feet
    united and cut flat by the sole, then everything united softly (`BLEND`). Parts add their
    distances only where they were evaluated (near their box); elsewhere they count as far away."""

    def __init__(self, shape: tuple[int, ...]) -> None:
        self.body = np.zeros(shape)
        self.feet = np.zeros(shape)
        self.tubes: dict[str, np.ndarray] = {}

    def add(self, part: Part, where: object, d: np.ndarray) -> None:
        if part.tube:
            target = self.tubes.setdefault(part.tube, np.zeros_like(self.body))
            target[where] += np.exp(-np.minimum(d, 1.0) / TUBE_BLEND)
        else:
            target = self.feet if part.foot else self.body
            target[where] += np.exp(-np.minimum(d, 1.0) / BLEND)

    def distance(self, below_sole: np.ndarray) -> np.ndarray:
        """Signed distance, given how far below the sole plane each sample lies (sole - y)."""
        with np.errstate(divide="ignore"):
            body = self.body.copy()
            for total in self.tubes.values():
                body += total ** (TUBE_BLEND / BLEND)  # = exp(-d_tube / BLEND)
            cut = smooth_max(-BLEND * np.log(self.feet), below_sole, 0.5 * BLEND)
            body += np.exp(-cut / BLEND)
            return np.minimum(-BLEND * np.log(body), 6 * BLEND)


def body_sdf(parts: Sequence[Part], points: np.ndarray, sole: float) -> np.ndarray:
    """Signed distance of the body at points."""
    union = _Union((len(points),))
    for index, d in enumerate(part_distances(parts, points).T):
        near = np.isfinite(d)
        union.add(parts[index], near, d[near])
    return union.distance(sole - points[:, 1])


def grid_axes(parts: Sequence[Part], step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample positions: x mirrored about 0 with no sample on x = 0, y and z covering the body."""
    lo = np.min([p.shape.bounds()[0] for p in parts], axis=0) - 3 * step
    hi = np.max([p.shape.bounds()[1] for p in parts], axis=0) + 3 * step
    half = int(np.ceil(max(-lo[0], hi[0]) / step))
    xs = (np.arange(-half, half, dtype=np.float64) + 0.5) * step
    ys = lo[1] + step * np.arange(int(np.ceil((hi[1] - lo[1]) / step)) + 1)
    zs = lo[2] + step * np.arange(int(np.ceil((hi[2] - lo[2]) / step)) + 1)
    return xs, ys, zs


def grid_sdf(parts: Sequence[Part], sole: float, step: float) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
    """The body's signed distance on a grid, evaluated on the x > 0 half and mirrored bit-exactly.

    Each primitive is evaluated only inside its bounding box plus the blend margin.
    """
    xs, ys, zs = grid_axes(parts, step)
    positive = xs[len(xs) // 2 :]
    union = _Union((len(positive), len(ys), len(zs)))
    margin = 6 * BLEND
    for part in parts:
        lo, hi = part.shape.bounds()
        sx = slice(*np.searchsorted(positive, [lo[0] - margin, hi[0] + margin]))
        sy = slice(*np.searchsorted(ys, [lo[1] - margin, hi[1] + margin]))
        sz = slice(*np.searchsorted(zs, [lo[2] - margin, hi[2] + margin]))
        block = np.stack(np.meshgrid(positive[sx], ys[sy], zs[sz], indexing="ij"), axis=-1)
        if block.size:
            union.add(part, (sx, sy, sz), part.shape.sdf(block.reshape(-1, 3)).reshape(block.shape[:3]))
    half_values = union.distance(sole - ys[None, :, None] + np.zeros_like(union.body))
    return np.concatenate([half_values[::-1], half_values], axis=0), (xs, ys, zs)


# --------------------------------------------------------------------------------------------------
# Meshing: marching cubes, left half, decimation, mirror, relaxation
# --------------------------------------------------------------------------------------------------


def extract_surface(values: np.ndarray, axes: tuple[np.ndarray, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Marching cubes of the zero level in world coordinates, faces wound outward."""
    step = float(axes[1][1] - axes[1][0])
    verts, faces, _, _ = marching_cubes(values, 0.0, spacing=(step, step, step), method="lewiner")
    verts = verts.astype(np.float64) + np.array([axes[0][0], axes[1][0], axes[2][0]])
    faces = faces.astype(np.int64)
    return verts, faces if signed_volume(verts, faces) > 0 else faces[:, ::-1]


def signed_volume(verts: np.ndarray, faces: np.ndarray) -> float:
    """Enclosed volume, positive when the faces are wound outward."""
    tri = verts[faces]
    return float(np.sum(np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2]))) / 6.0)


def cut_left_half(verts: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The x >= 0 half of a closed mesh whose vertices all avoid x = 0; returns (verts, faces, on_cut)."""
    left = verts[:, 0] > 0.0
    inside = left[faces]
    kept = [faces[inside.all(axis=1)]]
    cut_index: dict[tuple[int, int], int] = {}
    new_points: list[np.ndarray] = []

    def cut(a: int, b: int) -> int:
        key = (min(a, b), max(a, b))
        if key not in cut_index:
            t = verts[a, 0] / (verts[a, 0] - verts[b, 0])
            point = verts[a] + t * (verts[b] - verts[a])
            point[0] = 0.0
            cut_index[key] = len(verts) + len(new_points)
            new_points.append(point)
        return cut_index[key]

    extra = []
    crossing = inside.any(axis=1) & ~inside.all(axis=1)
    for face, flags in zip(faces[crossing], inside[crossing], strict=True):
        if flags.sum() == 1:  # one vertex inside: keep the corner triangle (in, cut, cut)
            f = np.roll(face, -int(np.argmax(flags)))
            extra.append((f[0], cut(f[0], f[1]), cut(f[2], f[0])))
        else:  # two inside: keep the quad, split in two
            f = np.roll(face, -(int(np.argmin(flags)) + 1))
            c1, c2 = cut(f[1], f[2]), cut(f[2], f[0])
            extra += [(f[0], f[1], c1), (f[0], c1, c2)]
    all_verts = np.concatenate([verts, np.array(new_points).reshape(-1, 3)])
    all_faces = np.concatenate(kept + [np.array(extra, dtype=np.int64).reshape(-1, 3)])
    used = np.unique(all_faces)
    remap = np.full(len(all_verts), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    on_cut = used >= len(verts)
    return all_verts[used], remap[all_faces], on_cut


Vec = tuple[float, float, float]


def _cross(a: Vec, b: Vec, c: Vec) -> Vec:
    """(b - a) x (c - a) in plain floats: the decimation loop is too fine-grained for numpy."""
    ux, uy, uz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    vx, vy, vz = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    return (uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx)


def _dist2(a: Vec, b: Vec) -> float:
    return (a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2


def _quality(a: Vec, b: Vec, c: Vec) -> float:
    """4*sqrt(3)*area / sum of squared edges: 1 for an equilateral triangle, 0 for a degenerate one."""
    n = _cross(a, b, c)
    area2 = (n[0] ** 2 + n[1] ** 2 + n[2] ** 2) ** 0.5
    return 2.0 * 3.0**0.5 * area2 / max(_dist2(a, b) + _dist2(b, c) + _dist2(c, a), 1e-30)


def _edge_set(faces: Sequence[Sequence[int]]) -> set[tuple[int, int]]:
    return {(min(p, q), max(p, q)) for f in faces for p, q in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0]))}


class _Decimator:
    """Greedy shortest-edge collapse of a half mesh whose boundary lies on x = 0.

    Edges shorter than 0.8 of the local target length are collapsed, shortest (relative) first, unless
    the collapse would break the manifold (link condition), pinch the boundary or join two boundary
    vertices by an inner edge (the mirror would then share it among four faces), flip or sliver a
    face, or make an edge longer than 1.4 targets. Boundary vertices stay on x = 0.
    """

    def __init__(self, verts: np.ndarray, faces: np.ndarray, boundary: np.ndarray, target: np.ndarray):
        self.pos: list[Vec] = [tuple(p) for p in verts.tolist()]
        self.faces: list[list[int]] = faces.tolist()
        self.face_alive = [True] * len(faces)
        self.boundary: list[bool] = boundary.tolist()
        self.target: list[float] = target.tolist()
        self.alive = [True] * len(verts)
        self.version = [0] * len(verts)
        self.vf: list[set[int]] = [set() for _ in range(len(verts))]
        for index, face in enumerate(self.faces):
            for v in face:
                self.vf[v].add(index)
        self.heap: list[tuple[float, int, int, int, int]] = []
        for a, b in sorted(_edge_set(self.faces)):
            self._push(a, b)

    def neighbours(self, v: int) -> set[int]:
        out = {w for f in self.vf[v] for w in self.faces[f]}
        out.discard(v)
        return out

    def _push(self, a: int, b: int) -> None:
        cost = _dist2(self.pos[a], self.pos[b]) ** 0.5 / min(self.target[a], self.target[b])
        if cost < 0.8:
            heapq.heappush(self.heap, (cost, min(a, b), max(a, b), self.version[a], self.version[b]))

    def _try_collapse(self, u: int, v: int) -> bool:
        shared = self.vf[u] & self.vf[v]
        interior = len(shared) == 2
        bu, bv = self.boundary[u], self.boundary[v]
        if len(shared) not in (1, 2) or (interior and bu and bv) or (not interior and not (bu and bv)):
            return False
        nu, nv = self.neighbours(u), self.neighbours(v)
        opposite = {w for f in shared for w in self.faces[f]} - {u, v}
        if nu & nv != opposite:
            return False
        if any(len(self.neighbours(w)) <= (2 if self.boundary[w] else 3) for w in opposite):
            return False
        if bu != bv:
            keep, drop = (u, v) if bu else (v, u)
            point = self.pos[keep]
        else:
            keep, drop = u, v
            a, b = self.pos[u], self.pos[v]
            point = (0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2]))
        n_keep, n_drop = (nu, nv) if keep == u else (nv, nu)
        moved = n_drop - n_keep - {keep}
        inner_edge_to_boundary = any(self.boundary[w] and len(self.vf[drop] & self.vf[w]) == 2 for w in moved)
        if self.boundary[keep] and inner_edge_to_boundary:
            return False  # a chord between two boundary vertices would pinch the mirrored mesh
        limit2 = (1.4 * min(self.target[u], self.target[v])) ** 2
        px, py, pz = point
        for w in (nu | nv) - {u, v}:
            q = self.pos[w]
            if (q[0] - px) ** 2 + (q[1] - py) ** 2 + (q[2] - pz) ** 2 > limit2:
                return False
        for f in (self.vf[u] | self.vf[v]) - shared:
            corners = [self.pos[w] for w in self.faces[f]]
            bx, by, bz = _cross(*corners)
            corners = [point if w in (u, v) else self.pos[w] for w in self.faces[f]]
            ax, ay, az = _cross(*corners)
            area2 = ax * ax + ay * ay + az * az
            if bx * ax + by * ay + bz * az <= 0.3 * ((bx * bx + by * by + bz * bz) * area2) ** 0.5:
                return False
            c0, c1, c2 = corners
            edges = _dist2(c0, c1) + _dist2(c1, c2) + _dist2(c2, c0)
            if 2.0 * 3.0**0.5 * area2**0.5 < 0.15 * edges:  # quality below 0.15
                return False
        for f in shared:
            self.face_alive[f] = False
            for w in self.faces[f]:
                self.vf[w].discard(f)
        for f in self.vf[drop]:
            self.faces[f] = [keep if w == drop else w for w in self.faces[f]]
            self.vf[keep].add(f)
        self.vf[drop] = set()
        self.alive[drop] = False
        self.pos[keep] = point
        self.target[keep] = min(self.target[u], self.target[v])
        self.version[keep] += 1
        for w in sorted(self.neighbours(keep)):
            self._push(keep, w)
        return True

    def collapse(self) -> None:
        while self.heap:
            _, a, b, va, vb = heapq.heappop(self.heap)
            if self.alive[a] and self.alive[b] and self.version[a] == va and self.version[b] == vb:
                self._try_collapse(a, b)

    def _try_flip(self, a: int, b: int) -> bool:
        """Flip edge ab to cd when that raises the worse triangle's quality (and nothing folds)."""
        shared = sorted(self.vf[a] & self.vf[b])
        if len(shared) != 2:
            return False
        f1, f2 = shared
        face = self.faces[f1]
        i = face.index(a)
        if face[(i + 1) % 3] != b:
            a, b = b, a
        c = next(w for w in self.faces[f1] if w not in (a, b))
        d = next(w for w in self.faces[f2] if w not in (a, b))
        if c == d or d in self.neighbours(c) or (self.boundary[c] and self.boundary[d]):
            return False
        pa, pb, pc, pd = self.pos[a], self.pos[b], self.pos[c], self.pos[d]
        before = min(_quality(pa, pb, pc), _quality(pb, pa, pd))
        after = min(_quality(pc, pa, pd), _quality(pd, pb, pc))
        if after <= before + 0.02:
            return False
        n1, n2 = _cross(pa, pb, pc), _cross(pb, pa, pd)
        m1, m2 = _cross(pc, pa, pd), _cross(pd, pb, pc)
        ref = (n1[0] + n2[0], n1[1] + n2[1], n1[2] + n2[2])
        for m in (m1, m2):
            dot = m[0] * ref[0] + m[1] * ref[1] + m[2] * ref[2]
            if dot <= 0.8 * (sum(x * x for x in m) * sum(x * x for x in ref)) ** 0.5:
                return False
        self.faces[f1], self.faces[f2] = [c, a, d], [d, b, c]
        self.vf[a].discard(f2)
        self.vf[b].discard(f1)
        self.vf[c].add(f2)
        self.vf[d].add(f1)
        return True

    def flip(self, passes: int = 6) -> None:
        """Passes of quality-improving flips; after the first, only around the last pass's flips."""
        touched = [v for v, ok in enumerate(self.alive) if ok]
        for _ in range(passes):
            edges = sorted({(min(v, w), max(v, w)) for v in touched for w in self.neighbours(v)})
            touched_set: set[int] = set()
            for a, b in edges:
                if self._try_flip(a, b):
                    touched_set.update(w for f in self.vf[a] | self.vf[b] for w in self.faces[f])
            if not touched_set:
                return
            touched = sorted(touched_set)

    def result(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        used = np.flatnonzero(self.alive)
        remap = np.full(len(self.pos), -1, dtype=np.int64)
        remap[used] = np.arange(len(used))
        faces = np.array([f for f, ok in zip(self.faces, self.face_alive, strict=True) if ok], dtype=np.int64)
        return np.array(self.pos)[used], remap[faces], np.array(self.boundary)[used]


def decimate_half(
    verts: np.ndarray, faces: np.ndarray, boundary: np.ndarray, target: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Coarsen the half mesh to the per-vertex target edge length, then flip edges for better
    triangles (see `_Decimator`)."""
    decimator = _Decimator(verts, faces, boundary, target)
    decimator.collapse()
    decimator.flip()
    return decimator.result()


@dataclass(frozen=True)
class SymmetricMesh:
    """A mesh laid out as [midline vertices (x = 0), left vertices (x > 0), their mirrors].

    Vertex `n_mid + i` (left) mirrors vertex `n_mid + n_side + i` (right); the layout makes every
    per-vertex quantity exactly symmetric by computing it on the left and copying it across.
    """

    verts: np.ndarray
    faces: np.ndarray
    n_mid: int
    n_side: int

    @property
    def half(self) -> slice:
        """Midline and left vertices: the ones computed; the right ones are their mirrors."""
        return slice(0, self.n_mid + self.n_side)

    def mirror_index(self) -> np.ndarray:
        """For every vertex, the index of its mirror image (midline vertices are their own)."""
        mid = np.arange(self.n_mid)
        left = self.n_mid + np.arange(self.n_side)
        return np.concatenate([mid, left + self.n_side, left])

    def complete(self, half_values: np.ndarray, flip: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
        """Full per-vertex array from its midline+left part; `flip` mirrors one value array."""
        return np.concatenate([half_values, flip(half_values[self.n_mid :])])


def mirror_points(p: np.ndarray) -> np.ndarray:
    """Reflect points through x = 0."""
    return p * MIRROR


def mirror_half_mesh(verts: np.ndarray, faces: np.ndarray, boundary: np.ndarray) -> SymmetricMesh:
    """Weld a half mesh to its reflection along the cut; right faces are wound the other way."""
    order = np.concatenate([np.flatnonzero(boundary), np.flatnonzero(~boundary)])
    n_mid, n_side = int(boundary.sum()), int((~boundary).sum())
    position = np.empty(len(verts), dtype=np.int64)
    position[order] = np.arange(len(verts))
    left_faces = position[faces]
    mirror = np.concatenate([np.arange(n_mid), np.arange(n_mid, n_mid + n_side) + n_side])
    right_faces = mirror[left_faces][:, ::-1]
    v = verts[order].copy()
    v[:n_mid, 0] = 0.0
    all_verts = np.concatenate([v, mirror_points(v[n_mid:])])
    return SymmetricMesh(all_verts, np.concatenate([left_faces, right_faces]), n_mid, n_side)


def symmetrize(mesh: SymmetricMesh, verts: np.ndarray) -> np.ndarray:
    """Copy the left half onto the right and put midline vertices back on x = 0."""
    half = verts[mesh.half].copy()
    half[: mesh.n_mid, 0] = 0.0
    return mesh.complete(half, mirror_points)


def vertex_normals(verts: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals (unit)."""
    tri = verts[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    out = np.zeros_like(verts)
    for k in range(3):
        np.add.at(out, faces[:, k], n)
    return out / np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-30)


def adjacency(faces: np.ndarray, n: int) -> scipy.sparse.csr_matrix:
    """Symmetric 0/1 vertex adjacency."""
    i = faces[:, [0, 1, 2, 1, 2, 0]].ravel()
    j = faces[:, [1, 2, 0, 0, 1, 2]].ravel()
    a = scipy.sparse.coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n)).tocsr()
    a.data[:] = 1.0
    return a


def project_to_surface(parts: Sequence[Part], sole: float, p: np.ndarray, steps: int = 1) -> np.ndarray:
    """Newton steps along the SDF gradient (forward differences) onto its zero level."""
    eps = 1e-5
    for _ in range(steps):
        d = body_sdf(parts, p, sole)
        grad = np.stack([body_sdf(parts, p + eps * axis, sole) - d for axis in np.eye(3)], axis=1) / eps
        p = p - (d / np.maximum(np.sum(grad**2, axis=1), 1e-12))[:, None] * grad
    return p


def relax(mesh: SymmetricMesh, parts: Sequence[Part], sole: float, iterations: int = 8) -> SymmetricMesh:
    """Tangential Laplacian smoothing, re-projected onto the surface: evens out triangle shapes."""
    a = adjacency(mesh.faces, len(mesh.verts))
    mean = scipy.sparse.diags(1.0 / np.asarray(a.sum(axis=1)).ravel()) @ a
    v = mesh.verts.copy()
    for iteration in range(iterations):
        n = vertex_normals(v, mesh.faces)
        step = mean @ v - v
        step -= np.sum(step * n, axis=1, keepdims=True) * n
        moved = v + 0.5 * step
        steps = 3 if iteration == iterations - 1 else 1
        half = project_to_surface(parts, sole, moved[mesh.half], steps=steps)
        v = symmetrize(mesh, mesh.complete(half, mirror_points))
    return dataclasses.replace(mesh, verts=v)


def neutral_mesh(step: float = GRID_STEP) -> SymmetricMesh:
    """The one topology shared by all genders: meshed from the neutral body's SDF."""
    dims, ctl = NEUTRAL_DIMS, Controls()
    parts = body_parts(dims, ctl)
    sole = sole_height(dims, ctl, design_joints(dims, ctl))
    values, axes = grid_sdf(parts, sole, step)
    verts, faces = extract_surface(values, axes)
    half_v, half_f, on_cut = cut_left_half(verts, faces)
    own = ownership(parts, half_v, DEFORM_TEMPERATURE)
    target = EDGE_SCALE * own @ np.array([p.edge for p in parts])
    half_v, half_f, on_cut = decimate_half(half_v, half_f, on_cut, target)
    return relax(mirror_half_mesh(half_v, half_f, on_cut), parts, sole)


def ownership(parts: Sequence[Part], points: np.ndarray, temperature: float) -> np.ndarray:
    """(N, P) soft assignment of points to primitives: softmax of -distance / temperature."""
    d = part_distances(parts, points)
    logits = -(d - np.min(d, axis=1, keepdims=True)) / temperature
    w = np.exp(logits)
    return w / np.sum(w, axis=1, keepdims=True)


# --------------------------------------------------------------------------------------------------
# Deformation: carry the neutral mesh to other dimensions and controls
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Embedding:
    """Where each computed (midline + left) vertex sits in the neutral primitives that carry it."""

    rest_parts: tuple[Part, ...]
    carriers: tuple[tuple[int, np.ndarray, np.ndarray, np.ndarray], ...]  # (part, vertex ids, local, share)
    breast_profile: np.ndarray


def breast_profile(points: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """Bump height (0..1) of the breasts on the neutral chest: compact, rounded, fuller below centre."""
    out = np.zeros(len(points))
    cy = joints[9, 1] + 0.008
    for side in (1.0, -1.0):
        dx = (points[:, 0] - side * 0.086) / 0.076
        dy = points[:, 1] - cy
        dy = np.where(dy > 0, dy / 0.092, dy / 0.062)
        out += np.maximum(1.0 - dx**2 - dy**2, 0.0) ** 2
    return out * ramp(points[:, 2], 0.02, 0.07)


def embed_mesh(mesh: SymmetricMesh) -> Embedding:
    """Local coordinates of every computed vertex in each primitive with a noticeable share of it."""
    parts = tuple(body_parts(NEUTRAL_DIMS, Controls()))
    points = mesh.verts[mesh.half]
    share = ownership(parts, points, DEFORM_TEMPERATURE)
    share[share < 1e-9] = 0.0
    share /= share.sum(axis=1, keepdims=True)
    carriers = []
    for index, part in enumerate(parts):
        ids = np.flatnonzero(share[:, index] > 0.0)
        if len(ids):
            carriers.append((index, ids, part.shape.local(points[ids]), share[ids, index]))
    joints = design_joints(NEUTRAL_DIMS, Controls())
    return Embedding(parts, tuple(carriers), breast_profile(points, joints))


def deform(mesh: SymmetricMesh, emb: Embedding, dims: Dims, ctl: Controls) -> np.ndarray:
    """The neutral mesh carried to a body's dimensions and controls (exactly symmetric)."""
    parts = body_parts(dims, ctl)
    half = np.zeros((mesh.n_mid + mesh.n_side, 3))
    for index, ids, local, share in emb.carriers:
        half[ids] += share[:, None] * parts[index].shape.embed(local, emb.rest_parts[index].shape)
    verts = symmetrize(mesh, mesh.complete(half, mirror_points))
    if dims.breast > 0.0:  # pushed out along the normal turned forward and a little down
        push = vertex_normals(verts, mesh.faces)[mesh.half] + (0.0, -0.15, 0.7)
        push /= np.linalg.norm(push, axis=1, keepdims=True)
        half = verts[mesh.half] + (dims.breast * ctl.size * emb.breast_profile)[:, None] * push
        verts = symmetrize(mesh, mesh.complete(half, mirror_points))
    return verts


def shape_directions(mesh: SymmetricMesh, emb: Embedding, dims: Dims) -> np.ndarray:
    """(V, 3, 10) per-unit β displacements: central differences at β = 0 of this body."""
    out = np.zeros((len(mesh.verts), 3, NUM_BETAS))
    for k in range(NUM_BETAS):
        unit = np.zeros(NUM_BETAS)
        unit[k] = 1.0
        plus = deform(mesh, emb, dims, controls_for(unit))
        minus = deform(mesh, emb, dims, controls_for(-unit))
        out[:, :, k] = 0.5 * (plus - minus)
    return out


# --------------------------------------------------------------------------------------------------
# Skinning weights
# --------------------------------------------------------------------------------------------------

LEG_BONES = {1: (1, 4, 7, 10), -1: (2, 5, 8, 11)}
ARM_BONES = {1: (13, 16, 18, 20, 22), -1: (14, 17, 19, 21, 23)}
SIDE_BONES = {1: LEG_BONES[1] + ARM_BONES[1], -1: LEG_BONES[-1] + ARM_BONES[-1]}
SWAP = np.arange(NUM_JOINTS)
for _left, _right in LEFT_RIGHT_PAIRS:
    SWAP[_left], SWAP[_right] = _right, _left


def thigh_fraction(p: np.ndarray, j: np.ndarray) -> np.ndarray:
    """How much a point belongs to a thigh rather than the pelvis: by height below the hip joints,
    fading to the pelvis towards the crotch midline so the crotch stretches over a few cm, not one
    edge (and neither thigh reaches the midline)."""
    below_hip = ramp(j[1, 1] - p[:, 1], -0.03, 0.10)
    medial = 1.0 - ramp(np.abs(p[:, 0]), 0.0, 0.05)
    near_crotch = 1.0 - ramp(j[1, 1] - CROTCH_DROP - p[:, 1], 0.025, 0.085)
    return below_hip * (1.0 - medial * near_crotch)


def leg_rule(p: np.ndarray, j: np.ndarray, side: int) -> np.ndarray:
    """Pelvis -> thigh -> shin -> foot -> toes, by horizontal planes at hip, knee and ankle and a
    vertical plane at the ball of the foot."""
    hip, knee, ankle, foot = LEG_BONES[side]
    below_hip = thigh_fraction(p, j)
    below_knee = ramp(j[knee, 1] - p[:, 1], -0.045, 0.045)
    below_ankle = ramp(j[ankle, 1] - p[:, 1], -0.02, 0.03)
    past_ball = ramp(p[:, 2] - j[foot, 2], -0.02, 0.02)
    w = np.zeros((len(p), NUM_JOINTS))
    w[:, 0] = 1.0 - below_hip
    w[:, hip] = below_hip * (1.0 - below_knee)
    w[:, knee] = below_hip * below_knee * (1.0 - below_ankle)
    w[:, ankle] = below_hip * below_knee * below_ankle * (1.0 - past_ball)
    w[:, foot] = below_hip * below_knee * below_ankle * past_ball
    return w


def arm_rule(p: np.ndarray, j: np.ndarray, side: int, fingers: bool = True) -> np.ndarray:
    """Collar -> upper arm -> forearm -> hand -> fingers, by planes across the arm (x) at each joint.
    The thumb (`fingers=False`) stays with the wrist."""
    collar, shoulder, elbow, wrist, hand = ARM_BONES[side]
    x = side * p[:, 0]
    past_shoulder = ramp(x - side * j[shoulder, 0], -0.05, 0.025)
    past_elbow = ramp(x - side * j[elbow, 0], -0.035, 0.035)
    past_wrist = ramp(x - side * j[wrist, 0], -0.02, 0.02)
    past_hand = ramp(x - side * j[hand, 0], -0.012, 0.02) if fingers else np.zeros(len(p))
    w = np.zeros((len(p), NUM_JOINTS))
    w[:, collar] = 1.0 - past_shoulder
    w[:, shoulder] = past_shoulder * (1.0 - past_elbow)
    w[:, elbow] = past_shoulder * past_elbow * (1.0 - past_wrist)
    w[:, wrist] = past_shoulder * past_elbow * past_wrist * (1.0 - past_hand)
    w[:, hand] = past_shoulder * past_elbow * past_wrist * past_hand
    return w


def _move(w: np.ndarray, source: int, target: np.ndarray, fraction: np.ndarray) -> None:
    """Hand a fraction of one bone's weight to a per-vertex target bone (in place)."""
    moved = fraction * w[:, source]
    w[:, source] -= moved
    np.add.at(w, (np.arange(len(w)), target), moved)


def trunk_rule(p: np.ndarray, j: np.ndarray, side: int = 0) -> np.ndarray:
    """Pelvis and spine by height; collars on the upper sides, shoulders on top of the shoulder, the
    hip bones on the buttocks (never on the crotch midline)."""
    y, ax = p[:, 1], np.abs(p[:, 0])
    left = p[:, 0] >= 0.0
    up = [
        ramp(y - j[3, 1], -0.04, 0.04),  # pelvis -> spine1
        ramp(y - j[6, 1], -0.035, 0.035),  # spine1 -> spine2
        ramp(y - j[9, 1], -0.03, 0.04),  # spine2 -> spine3
        ramp(y - j[12, 1], -0.03, 0.015),  # spine3 -> neck
    ]
    w = np.zeros((len(p), NUM_JOINTS))
    w[:, 0] = 1.0 - up[0]
    w[:, 3] = up[0] * (1.0 - up[1])
    w[:, 6] = up[0] * up[1] * (1.0 - up[2])
    w[:, 9] = up[0] * up[1] * up[2] * (1.0 - up[3])
    w[:, 12] = up[0] * up[1] * up[2] * up[3]
    collar = ramp(ax, 0.045, 0.10) * ramp(y - j[9, 1], 0.04, 0.11)
    _move(w, 9, np.where(left, 13, 14), collar)
    _move(w, 12, np.where(left, 13, 14), collar)
    for bone_side, collar_bone, shoulder_bone in ((True, 13, 16), (False, 14, 17)):
        mask = left == bone_side
        lateral = ramp(ax - abs(j[shoulder_bone, 0]), -0.05, 0.025)
        onto = lateral * ramp(y - (j[shoulder_bone, 1] - 0.10), 0.0, 0.06)
        _move(w, collar_bone, np.full(len(p), shoulder_bone), onto * mask)
    _move(w, 0, np.where(left, 1, 2), thigh_fraction(p, j))
    return w


def neck_rule(p: np.ndarray, j: np.ndarray, side: int = 0) -> np.ndarray:
    """The trunk's rule (spine3 -> neck), then neck -> head at the head joint."""
    w = trunk_rule(p, j)
    _move(w, 12, np.full(len(p), 15), ramp(p[:, 1] - j[15, 1], -0.03, 0.02))
    return w


def head_rule(p: np.ndarray, j: np.ndarray, side: int = 0) -> np.ndarray:
    """Everything of the skull, face and ears is the head bone's."""
    w = np.zeros((len(p), NUM_JOINTS))
    w[:, 15] = 1.0
    return w


RULES: dict[str, Callable[[np.ndarray, np.ndarray, int], np.ndarray]] = {
    "leg": leg_rule,
    "arm": arm_rule,
    "thumb": lambda p, j, side: arm_rule(p, j, side, fingers=False),
    "trunk": trunk_rule,
    "neck": neck_rule,
    "head": head_rule,
}


def prune_weights(w: np.ndarray, keep: int = 4, floor: float = 0.05) -> np.ndarray:
    """At most `keep` influences, each >= `floor` after renormalising.

    A soft shrink first (continuous), then repeated hard pruning; afterwards a weight above
    1 - floor can only be exactly 1, so such vertices move rigidly with their bone.
    """
    w = np.maximum(w, 0.0)
    order = np.argsort(-w, axis=1, kind="stable")
    w[np.arange(len(w))[:, None], order[:, keep:]] = 0.0
    w /= w.sum(axis=1, keepdims=True)
    w = np.maximum(w - 0.6 * floor, 0.0)
    w /= w.sum(axis=1, keepdims=True)
    while True:
        small = (w > 0.0) & (w < floor)
        if not small.any():
            return w
        w[small] = 0.0
        w /= w.sum(axis=1, keepdims=True)


def skinning_weights(mesh: SymmetricMesh, smoothing: int = 3) -> np.ndarray:
    """(V, 24) weights from the bone rules of the primitives owning each vertex, smoothed on the mesh,
    kept to their own side of the body, pruned and made exactly symmetric."""
    parts = body_parts(NEUTRAL_DIMS, Controls())
    joints = design_joints(NEUTRAL_DIMS, Controls())
    p = mesh.verts
    share = ownership(parts, p, LABEL_TEMPERATURE)
    w = np.zeros((len(p), NUM_JOINTS))
    groups: dict[tuple[str, int], np.ndarray] = {}
    for index, part in enumerate(parts):
        key = (part.rule, part.side)
        groups[key] = groups.get(key, 0.0) + share[:, index]
    for (rule, side), fraction in groups.items():
        w += fraction[:, None] * RULES[rule](p, joints, side)
    a = adjacency(mesh.faces, len(p))
    mean = scipy.sparse.diags(1.0 / np.asarray(a.sum(axis=1)).ravel()) @ a
    for _ in range(smoothing):
        w = 0.5 * w + 0.5 * (mean @ w)
    for side, bones in SIDE_BONES.items():
        wrong = -side * p[:, 0] >= 0.0  # the other side, and the midline for both
        w[np.ix_(wrong, bones)] = 0.0
    w = prune_weights(w)
    half = w[mesh.half]
    return mesh.complete(half, lambda right: right[:, SWAP])


# --------------------------------------------------------------------------------------------------
# Joint regressor and landmarks
# --------------------------------------------------------------------------------------------------

SPINE_RINGS = (0, 3, 6, 9)  # joints inside the trunk: regressed from a horizontal ring of vertices


def regressor_row(
    points: np.ndarray, joint: np.ndarray, dirs: np.ndarray, joint_dirs: np.ndarray
) -> tuple[np.ndarray, float]:
    """Non-negative weights summing to 1 that average `points` onto `joint`, closest to uniform.

    The same weights should also move the joint as the design does for each β (`dirs` are the
    points' per-unit-β displacements (k, 3, 10), `joint_dirs` the joint's (3, 10)); that is asked in
    the least-squares sense. Solved as a non-negative least-squares with the equalities weighted
    heavily, then polished onto the template equalities exactly on the active set. Returns the
    weights and the remaining template error (m).
    """
    k = len(points)
    exact = np.vstack([np.ones(k), points.T])
    target = np.concatenate([[1.0], joint])
    follow = dirs.transpose(1, 2, 0).reshape(-1, k)
    system = np.vstack([1e3 * exact, 3e2 * follow, np.eye(k)])
    rhs = np.concatenate([1e3 * target, 3e2 * joint_dirs.reshape(-1), np.full(k, 1.0 / k)])
    w = scipy.optimize.nnls(system, rhs, maxiter=50 * k)[0]
    for _ in range(8):
        active = w > 1e-12
        sub = exact[:, active]
        w[active] += sub.T @ np.linalg.lstsq(sub @ sub.T, target - exact @ w, rcond=None)[0]
        w = np.maximum(w, 0.0)
    return w, float(np.linalg.norm(exact @ w - target))


def joint_candidates(j: int, verts: np.ndarray, owner: np.ndarray, at: np.ndarray, grow: float) -> np.ndarray:
    """Vertices around joint j (designed at `at`) whose dominant bone (`owner`) meets there.

    Trunk joints take a horizontal ring of the trunk; the others the nearest such vertices, out to
    `grow` times the nearest distance (grown by the caller until the joint lies in their hull).
    """
    children = [c for c, parent in enumerate(SMPL_PARENTS) if parent == j]
    allowed = {j, *children} | ({SMPL_PARENTS[j]} if SMPL_PARENTS[j] >= 0 else set())
    ok = np.isin(owner, sorted(allowed))
    if at[0] > 1e-9:
        ok &= verts[:, 0] > 0.0
    elif at[0] < -1e-9:
        ok &= verts[:, 0] < 0.0
    if j in SPINE_RINGS:
        ok &= np.abs(verts[:, 0]) < 0.22
        return np.flatnonzero(ok & (np.abs(verts[:, 1] - at[1]) < 0.012 * grow))
    d = np.linalg.norm(verts - at, axis=1)
    return np.flatnonzero(ok & (d < grow * float(np.min(d[ok])) + 0.005))


def joint_regressor(
    verts: np.ndarray, dirs: np.ndarray, weights: np.ndarray, joints: np.ndarray, joint_dirs: np.ndarray
) -> np.ndarray:
    """(24, V) rows of non-negative vertex weights that reproduce the designed joints on `verts` and
    follow them under each β."""
    dominant = np.argmax(weights, axis=1)
    out = np.zeros((NUM_JOINTS, len(verts)))
    for j in range(NUM_JOINTS):
        for grow in (1.3, 1.6, 2.0, 2.5, 3.0, 4.0):
            ids = joint_candidates(j, verts, dominant, joints[j], grow)
            if len(ids) < 8:
                continue
            w, error = regressor_row(verts[ids], joints[j], dirs[ids], joint_dirs[j])
            if error < 1e-9:
                break
        else:
            raise RuntimeError(f"cannot regress joint {SMPL_JOINT_NAMES[j]} from its vertices")
        out[j, ids] = w / w.sum()
    return out


def joint_directions(dims: Dims) -> np.ndarray:
    """(24, 3, 10) designed joint motion per unit β (central differences, like the shapedirs)."""
    out = np.zeros((NUM_JOINTS, 3, NUM_BETAS))
    for k in range(NUM_BETAS):
        unit = np.zeros(NUM_BETAS)
        unit[k] = 1.0
        plus, minus = design_joints(dims, controls_for(unit)), design_joints(dims, controls_for(-unit))
        out[:, :, k] = 0.5 * (plus - minus)
    return out


def symmetric_regressor(mesh: SymmetricMesh, regressor: np.ndarray) -> np.ndarray:
    """Make the regressor exactly mirror-symmetric: right rows mirror left rows, midline rows average."""
    mirror = mesh.mirror_index()
    mirrored = regressor[SWAP][:, mirror]
    return 0.5 * (regressor + mirrored)


def landmark_ids(mesh: SymmetricMesh, verts: np.ndarray) -> np.ndarray:
    """Vertex ids of smplx's extra keypoints (face, feet, finger tips) on the neutral template."""
    parts = body_parts(NEUTRAL_DIMS, Controls())
    j = design_joints(NEUTRAL_DIMS, Controls())
    own = ownership(parts, verts, LABEL_TEMPERATURE)
    names = [p.name for p in parts]
    left = verts[:, 0] > 0.0

    def owned(*part_names: str) -> np.ndarray:
        return own[:, [names.index(n) for n in part_names]].sum(axis=1) > 0.5

    def best(mask: np.ndarray, score: np.ndarray) -> int:
        return int(np.flatnonzero(mask)[np.argmax(score[mask])])

    x, y, z = verts.T
    head = owned("cranium", "jaw", "chin", "nose")
    ids = {"nose": best(head & (np.abs(x) < 1e-9), z)}
    eye_y = j[15, 1] + 0.090
    ids["leye"] = best(head & left & (np.abs(y - eye_y) < 0.012), z - 2.0 * np.abs(x - 0.032))
    ids["lear"] = best(owned("ear") & left, x)
    toes, foot = owned("toes") & left, owned("toes", "midfoot", "heel") & left
    ids["LBigToe"] = best(toes, z - 0.5 * (x - j[10, 0]))
    ids["LSmallToe"] = best(toes, z + 0.5 * (x - j[10, 0]))
    ids["LHeel"] = best(foot & (y < j[7, 1] - 0.04), -z - 0.3 * y)
    thumb = owned("thumb") & left
    thumb_part = parts[names.index("thumb")].shape
    direction = (thumb_part.b - thumb_part.a) / np.linalg.norm(thumb_part.b - thumb_part.a)
    ids["lthumb"] = best(thumb, verts @ direction)
    fingers = owned("fingers") & left
    width = NEUTRAL_DIMS.hand_half_width
    for name, across in (("lindex", 0.6), ("lmiddle", 0.2), ("lring", -0.2), ("lpinky", -0.6)):
        column = fingers & (np.abs(z - j[22, 2] - across * width) < 0.2 * width)
        ids[name] = best(column, x - 2.0 * np.abs(y - j[22, 1]))
    mirror = mesh.mirror_index()
    right = {
        "reye": "leye",
        "rear": "lear",
        "RBigToe": "LBigToe",
        "RSmallToe": "LSmallToe",
        "RHeel": "LHeel",
        "rthumb": "lthumb",
        "rindex": "lindex",
        "rmiddle": "lmiddle",
        "rring": "lring",
        "rpinky": "lpinky",
    }
    for r, source in right.items():
        ids[r] = int(mirror[ids[source]])
    return np.array([ids[name] for name in LANDMARK_NAMES], dtype=np.int64)


# --------------------------------------------------------------------------------------------------
# Files
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Rig:
    """What all three genders share: topology, embedding, skinning weights and landmarks."""

    mesh: SymmetricMesh
    embedding: Embedding
    weights: np.ndarray
    landmarks: np.ndarray


def build_rig() -> Rig:
    """Mesh the neutral body once and rig it; the genders are then deformations of it."""
    mesh = neutral_mesh()
    emb = embed_mesh(mesh)
    neutral = deform(mesh, emb, NEUTRAL_DIMS, Controls())
    return Rig(mesh, emb, skinning_weights(mesh), landmark_ids(mesh, neutral))


def gender_arrays(rig: Rig, gender: str) -> dict[str, np.ndarray]:
    """The arrays of one SMPL-layout file, keyed as SMPL's files are (plus the body's extras)."""
    dims = GENDER_DIMS[gender]
    verts = deform(rig.mesh, rig.embedding, dims, Controls())
    dirs = shape_directions(rig.mesh, rig.embedding, dims)
    joints = design_joints(dims, Controls())
    regressor = joint_regressor(verts, dirs, rig.weights, joints, joint_directions(dims))
    regressor = symmetric_regressor(rig.mesh, regressor)
    kintree = np.stack([np.array(SMPL_PARENTS, dtype=np.int64), np.arange(NUM_JOINTS, dtype=np.int64)])
    kintree[0, 0] = ROOT_PARENT
    return {
        "v_template": verts,
        "shapedirs": dirs.astype(np.float32),
        "posedirs": np.zeros((len(verts), 3, NUM_POSE_BASIS), dtype=np.float32),
        "J_regressor": regressor,
        "weights": rig.weights,
        "kintree_table": kintree,
        "f": rig.mesh.faces.astype(np.int64),
        "landmark_names": np.array(LANDMARK_NAMES),
        "landmark_vertex_ids": rig.landmarks,
        "beta_names": np.array(BETA_NAMES),
        "body_model_id": np.array(BODY_MODEL_ID),
        "gender": np.array(gender),
    }


def write_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """An .npz that is byte-identical for identical arrays (np.savez stamps the current time)."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for key, value in arrays.items():
            data = io.BytesIO()
            array = np.asarray(value)  # (np.ascontiguousarray would turn 0-d names into 1-d arrays)
            array = array if array.flags.c_contiguous else array.copy(order="C")
            np.lib.format.write_array(data, array, version=(1, 0), allow_pickle=False)
            info = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            archive.writestr(info, data.getvalue())
    path.write_bytes(buffer.getvalue())


def build_body_files(out_dir: Path) -> list[Path]:
    """Build the three bundled body files into `out_dir`; returns their paths (female, male, neutral)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rig = build_rig()
    paths = []
    for gender in ("female", "male", "neutral"):
        path = out_dir / GENDER_FILES[gender]
        write_npz(path, gender_arrays(rig, gender))
        paths.append(path)
    return paths


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Build the bundled procedural body files (deterministic).")
    parser.add_argument("--out", default=str(Path(__file__).resolve().parents[2] / "assets" / "body"))
    args = parser.parse_args(argv)
    for path in build_body_files(Path(args.out)):
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
