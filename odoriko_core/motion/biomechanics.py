"""Biomechanical measures of joint trajectories (T, 22, 3) in the z-up world frame.

The paper (appendix D) defines HEA, HSA and MCD in SMPL's y-up frame (X mediolateral, Y vertical,
Z anteroposterior). Here the world is z-up, so every clip is first turned into its heading frame —
rotated about z so its mean facing direction (from the hip axis) is +y — after which x is
mediolateral, y anteroposterior and z vertical, and the paper's [h_y, h_z] is our [h_z, h_y]:

- HEA (hip sagittal ellipse amplitude): std of the radius of the mean-centred hip-centre trajectory in
  the sagittal (vertical, anteroposterior) plane; Troje 2002, Barclay et al. 1978.
- HSA (hip sagittal semi-major axis): √λ₁ of that trajectory's covariance.
- MCD (mediolateral centre-of-mass displacement): peak-to-peak of the linearly detrended mediolateral
  coordinate of the mean of the 22 joints; Hsue & Su 2014.
- Jitter: the mean joint acceleration, |x(t+1) − 2x(t) + x(t−1)|, a smoothness check on generated motion.
- Jump apex: the first jump's flight height, its take-off found from the feet, so generated jumps (which
  carry no flight flag) are read as the corpus's are.

For locomotion the hip's path carries the walk's progression, metres against an ellipse of a few
centimetres. `treadmill_frame` takes it out first — Troje's walkers are filmed on a treadmill — by
following the path, so a walk that curves is measured like a straight one. The paper's dances are in
place and use the plain definition.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LEFT_HIP, RIGHT_HIP = 1, 2


def _check(joints: np.ndarray) -> np.ndarray:
    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 3 or joints.shape[1] < 22 or joints.shape[2] != 3 or joints.shape[0] < 3:
        raise ValueError(f"joints must be (T >= 3, 22, 3), got {joints.shape}")
    return joints[:, :22]


def _linear_detrend(values: np.ndarray) -> np.ndarray:
    t = np.arange(len(values), dtype=np.float64)
    slope, intercept = np.polyfit(t, values, 1)
    return values - (slope * t + intercept)


def _facing(joints: np.ndarray) -> np.ndarray:
    """(T, 2) horizontal facing direction per frame: (left hip − right hip) × ẑ, unnormalised."""
    across = joints[:, LEFT_HIP, :2] - joints[:, RIGHT_HIP, :2]  # points to the body's left
    return np.stack((across[:, 1], -across[:, 0]), axis=1)


def _turn_to_plus_y(facing: np.ndarray) -> np.ndarray:
    """Rotations about z, (..., 3, 3), that turn horizontal directions `facing` (..., 2) onto +y."""
    yaw = np.arctan2(-facing[..., 0], facing[..., 1])
    cos, sin = np.cos(yaw), np.sin(yaw)
    rotation = np.zeros((*yaw.shape, 3, 3))
    rotation[..., 0, 0], rotation[..., 0, 1], rotation[..., 1, 0], rotation[..., 1, 1] = cos, sin, -sin, cos
    rotation[..., 2, 2] = 1.0
    return rotation


def heading_frame(joints: np.ndarray) -> np.ndarray:
    """Rotate (T, 22, 3) joints about z so the clip's mean facing (hip axis × up) points along +y."""
    joints = _check(joints)
    return joints @ _turn_to_plus_y(_facing(joints).sum(axis=0)).T


def _local_quadratic(values: np.ndarray, sigma: float) -> np.ndarray:
    """Each frame's value of a quadratic fitted by least squares to the frames within 4σ, weighted by a
    Gaussian of `sigma` frames around it: a low-pass that follows a curve's bend (a plain average would
    cut it) and needs no padding at the ends, where the fit simply has one side."""
    half = int(4 * sigma)
    offset = np.arange(-half, half + 1, dtype=np.float64)
    neighbours = np.arange(len(values))[:, None] + np.arange(-half, half + 1)[None, :]  # (T, W)
    inside = (neighbours >= 0) & (neighbours < len(values))
    weights = np.exp(-0.5 * (offset / sigma) ** 2)[None, :] * inside
    design = np.stack((np.ones_like(offset), offset / sigma, (offset / sigma) ** 2), axis=-1)  # (W, 3)
    normal = np.einsum("tw,wi,wj->tij", weights, design, design)
    moments = np.einsum("tw,wi,twd->tid", weights, design, values[np.clip(neighbours, 0, len(values) - 1)])
    return np.linalg.solve(normal, moments)[:, 0]


def treadmill_frame(joints: np.ndarray, *, sigma: float = 15.0) -> np.ndarray:
    """Joints relative to where the body is and faces on average around each frame.

    Every frame is translated by the smoothed hip centre and turned about z by the smoothed facing
    direction, so what is left is the body's motion about its own progression, straight or curved. The
    smoother is a Gaussian-weighted local quadratic; at the default σ of 15 frames (0.75 s at 20 fps)
    it follows the progression and the bends of a path and keeps under 1 % of anything at a walk's
    stride frequency (0.8 Hz and up) or faster, so the oscillations HEA, HSA and MCD measure stay whole
    whatever the cadence.
    """
    joints = _check(joints)
    if not sigma > 0:
        raise ValueError(f"sigma must be a positive number of frames, got {sigma}")
    hip_centre = 0.5 * (joints[:, LEFT_HIP] + joints[:, RIGHT_HIP])
    smooth = _local_quadratic(np.concatenate((hip_centre, _facing(joints)), axis=1), sigma)
    centre, facing = smooth[:, :3], smooth[:, 3:]
    return np.einsum("tij,tkj->tki", _turn_to_plus_y(facing), joints - centre[:, None])


def _sagittal_hip(joints: np.ndarray) -> np.ndarray:
    framed = heading_frame(joints)
    hip = 0.5 * (framed[:, LEFT_HIP] + framed[:, RIGHT_HIP])
    sagittal = np.stack((hip[:, 2], hip[:, 1]), axis=1)  # (vertical, anteroposterior)
    return sagittal - sagittal.mean(axis=0)


def hip_ellipse_amplitude(joints: np.ndarray) -> float:
    """HEA: sample standard deviation of the hip centre's sagittal radius about its mean (metres)."""
    radius = np.linalg.norm(_sagittal_hip(joints), axis=1)
    return float(np.std(radius, ddof=1))


def hip_semi_major_axis(joints: np.ndarray) -> float:
    """HSA: √(largest eigenvalue) of the centred sagittal hip trajectory's covariance (metres)."""
    centred = _sagittal_hip(joints)
    covariance = centred.T @ centred / (len(centred) - 1)
    return float(np.sqrt(np.linalg.eigvalsh(covariance)[-1]))


def mediolateral_com_displacement(joints: np.ndarray) -> float:
    """MCD: peak-to-peak of the detrended mediolateral coordinate of the 22-joint mean (metres)."""
    centre = heading_frame(joints).mean(axis=1)
    lateral = _linear_detrend(centre[:, 0])
    return float(lateral.max() - lateral.min())


def hip_excursion(joints: np.ndarray, *, walking: bool) -> dict[str, float]:
    """HEA, HSA and MCD of one clip, as the results tables read them: a walk on the treadmill frame (its
    path taken out, so curved and wandering walks compare), anything else as it moves."""
    frame = treadmill_frame(joints) if walking else joints
    return {
        "HEA": hip_ellipse_amplitude(frame),
        "HSA": hip_semi_major_axis(frame),
        "MCD": mediolateral_com_displacement(frame),
    }


LEFT_ANKLE, RIGHT_ANKLE = 7, 8


@dataclass(frozen=True)
class GaitParameters:
    cadence: float  # steps per minute
    stride_length: float  # m, between successive plants of the same foot
    speed: float  # m/s, pelvis over the ground
    step_width: float  # m, mediolateral distance between the ankles at their plants


def mean_joint_acceleration(joints: np.ndarray) -> float:
    """Mean over frames and joints of the second difference's length, in metres per frame²."""
    joints = _check(joints)
    return float(np.linalg.norm(np.diff(joints, n=2, axis=0), axis=-1).mean())


def foot_plants(joints: np.ndarray, *, fps: float, joint: int, band: float = 0.02) -> np.ndarray:
    """Frames where a foot joint lands: it comes within `band` of its planted height (the 5th percentile
    of its height) after having been higher, moving slower than 0.4 m/s horizontally, at least 0.3 s
    after its previous landing."""
    joints = np.asarray(joints, dtype=np.float64)
    height = joints[:, joint, 2]
    planted_height = np.percentile(height, 5)
    speed = np.linalg.norm(np.diff(joints[:, joint, :2], axis=0), axis=1) * fps
    down = (height[1:] < planted_height + band) & (speed < 0.4)
    onsets = np.flatnonzero(down[1:] & ~down[:-1]) + 2
    # A foot rolling from heel to toe can flicker out of the band: a plant needs 0.3 s since the last.
    kept: list[int] = []
    for onset in onsets:
        if not kept or onset - kept[-1] >= 0.3 * fps:
            kept.append(int(onset))
    return np.asarray(kept, dtype=np.int64)


def stride_times(joints: np.ndarray, *, fps: float) -> np.ndarray:
    """Seconds between successive plants of the same foot (`foot_plants` of both ankles), both feet pooled."""
    joints = _check(joints)
    return np.concatenate(
        [np.diff(foot_plants(joints, fps=fps, joint=side)) / fps for side in (LEFT_ANKLE, RIGHT_ANKLE)]
    )


def gait_parameters(joints: np.ndarray, *, fps: float) -> GaitParameters:
    """Cadence, stride length, speed and step width of a steady straight gait, from ankle plants."""
    framed = heading_frame(joints)
    plants = {side: foot_plants(framed, fps=fps, joint=side) for side in (LEFT_ANKLE, RIGHT_ANKLE)}
    if min(len(p) for p in plants.values()) < 2:
        raise ValueError("need at least two plants of each foot")
    events = np.sort(np.concatenate(list(plants.values())))
    cadence = 60.0 * fps * (len(events) - 1) / (events[-1] - events[0])
    strides = [np.linalg.norm(np.diff(framed[p, side, :2], axis=0), axis=1) for side, p in plants.items()]
    stride_length = float(np.mean(np.concatenate(strides)))
    first, last = events[0], events[-1]
    speed = float(np.linalg.norm(framed[last, 0, :2] - framed[first, 0, :2]) * fps / (last - first))
    width = np.abs(
        np.mean(framed[plants[LEFT_ANKLE], LEFT_ANKLE, 0]) - np.mean(framed[plants[RIGHT_ANKLE], RIGHT_ANKLE, 0])
    )
    return GaitParameters(cadence=float(cadence), stride_length=stride_length, speed=speed, step_width=float(width))


def travel(joints: np.ndarray) -> float:
    """Ground-plane distance from the pelvis's first position to its last (joints (T, J, 3))."""
    return float(np.linalg.norm(joints[-1, 0, :2] - joints[0, 0, :2]))


def mediolateral_pelvis_range(joints: np.ndarray) -> float:
    """Peak-to-peak of the pelvis across the body (x of the heading frame): the sway of a standing body."""
    return float(np.ptp(heading_frame(joints)[:, 0, 0]))


def pelvis_range(joints: np.ndarray) -> float:
    """Peak-to-peak height of the pelvis."""
    return float(np.ptp(joints[:, 0, 2]))


def jump_height(joints: np.ndarray) -> float:
    """The pelvis's highest point over its standing height (the median of the first five frames)."""
    return float(joints[:, 0, 2].max() - np.median(joints[:5, 0, 2]))


FEET = (7, 8, 10, 11)  # ankles and toe bases
STANDING_MARGIN = 0.02  # m: a rise of the pelvis smaller than this over its standing height is no jump
FOOT_LIFT = 0.03  # m: the lowest foot joint this far above its standing height is off the floor


def jump_apex(joints: np.ndarray) -> float:
    """Flight height of the first jump: the pelvis apex of its first rise above its standing height (the
    clip's median), over its height at take-off, the last frame before the apex whose lowest foot joint is
    within `FOOT_LIFT` of its own standing height; never counted from below the standing height. NaN if
    the pelvis never rises `STANDING_MARGIN` above standing.

    No flight flag is needed, so generated motion is read as the corpus is: on corpus jumps this finds the
    frame before the flight the corpus planned, and a generated body whose feet leave the floor while it
    is still crouched is measured from its standing height instead."""
    joints = _check(joints)
    pelvis, feet = joints[:, 0, 2], joints[:, list(FEET), 2].min(axis=1)
    standing, feet_standing = np.median(pelvis), np.median(feet)
    rising = np.flatnonzero(pelvis > standing + STANDING_MARGIN)
    if not len(rising):
        return float("nan")
    first = int(rising[0])
    landed = pelvis[first:] <= standing + STANDING_MARGIN
    end = first + int(np.argmax(landed)) if landed.any() else len(pelvis)
    apex = first + int(np.argmax(pelvis[first:end]))
    takeoff = apex
    while takeoff > 0 and feet[takeoff] > feet_standing + FOOT_LIFT:
        takeoff -= 1
    return float(pelvis[apex] - max(pelvis[takeoff], standing))
