"""Dance quality in two feature spaces: FID_k / Div_k on kinetic and FID_g / Div_g on geometric features.

The features are the AIST++ API's (Li et al. 2021, "AI Choreographer", ICCV; `aist_plusplus/features`),
the ones Bailando (Siyao et al. 2022, CVPR) and LODGE (Li et al. 2024, CVPR) compute their FID_k,
FID_g ("FID_m" in their code), Div_k and Div_g on, and that the paper follows on FineDance:

- kinetic: per joint, the mean squared horizontal and vertical speed and the mean acceleration
  magnitude ("energy expenditure") — 3 numbers a joint, 72 for SMPL-24, 66 for LODGE's 22 joints;
- geometric: the 32 boolean relational pose features of the AIST++ code (a subset of Müller et al.
  2005, "Efficient content-based retrieval of motion capture data"), each averaged over frames.

Joints are (T, J, 3) in SMPL's joint order, metres, in this project's z-up world. The AIST++ code
is y-up; here z is the vertical: the horizontal speed uses (x, y) and the vertical one z, and the
geometric features' "up" and floor are +z and the lowest joint's z. Every other geometric quantity is
built from differences and cross products of joints, which a rotation carries along, so the features
are exactly those of the same clip turned y-up. How joints are framed before the features is the
caller's: Bailando subtracts the first frame's root from every joint, LODGE (FineDance) also makes
joints 1.. relative to the root in every frame.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.distance import pdist

from odoriko_core.evaluation.distribution import fid
from odoriko_core.skeleton import SMPL_JOINT_NAMES

UP = 2  # the world's vertical axis (z)

# Body lengths of the SMPL neutral template's joints (y-up, metres) that scale the geometric thresholds
# in Bailando's `manual_new.py`, the version its and LODGE's metrics use: humerus, shoulder width, hip width.
_LEFT_SHOULDER = np.array([1.99113488e-01, 2.36807942e-01, -1.80702247e-02])
HUMERUS = float(np.linalg.norm(_LEFT_SHOULDER - np.array([4.54445392e-01, 2.21158922e-01, -4.10167128e-02])))
SHOULDER_WIDTH = float(np.linalg.norm(_LEFT_SHOULDER - np.array([-1.91692337e-01, 2.36928746e-01, -1.23055102e-02])))
HIP_WIDTH = float(
    np.linalg.norm(
        np.array([5.64076714e-02, -3.23069185e-01, 1.09197125e-02])
        - np.array([-6.24834076e-02, -3.31302464e-01, 1.50412619e-02])
    )
)


def _joints(joints: np.ndarray, *, min_frames: int, min_joints: int = 1) -> np.ndarray:
    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 3 or joints.shape[0] < min_frames or joints.shape[1] < min_joints or joints.shape[2] != 3:
        raise ValueError(f"joints must be (T >= {min_frames}, J >= {min_joints}, 3), got {joints.shape}")
    return joints


def _window_mean(values: np.ndarray, first: np.ndarray, last: np.ndarray) -> np.ndarray:
    """Mean of values[first[i] : last[i] + 1] for each i, the bounds clipped to the array."""
    first, last = np.clip(first, 0, len(values) - 1), np.clip(last, 0, len(values) - 1)
    total = np.concatenate((np.zeros_like(values[:1]), np.cumsum(values, axis=0)))
    return (total[last + 1] - total[first]) / (last - first + 1)[:, None, None]


def kinetic_features(joints: np.ndarray, *, fps: float, window: int = 2) -> np.ndarray:
    """(3J,) per joint [mean |v_horizontal|², mean v_vertical², mean |a|]: the AIST++ kinetic features.

    AIST++ `extract_kinetic_features`, as Bailando and LODGE copy it: at every frame t = 1..T−1 the
    velocity is the mean of the frame-to-frame steps x[k] − x[k−1] with k within ±`window` frames of t,
    divided by the frame time; the acceleration the mean of the second differences
    x[c+1] − 2x[c] + x[c−1] with c within ±`window` of t, divided by its square; the three numbers are
    the means over t of the squared horizontal speed, the squared vertical speed and the acceleration's
    magnitude ("kinetic energy" without the ½m, and "energy expenditure"). The AIST++ API's own
    `calc_average_acceleration` has a precedence slip (x[c] − x[c−1]/Δt), which makes the acceleration
    depend on where the joint is; this follows Bailando's corrected copy. Units: m²/s², m²/s², m/s² at
    `fps` frames a second (AIST++/Bailando: 60, LODGE/FineDance: 30, this project's motion: 20).
    """
    joints = _joints(joints, min_frames=3)
    if not fps > 0 or window < 1:
        raise ValueError(f"need fps > 0 and window >= 1, got {fps}, {window}")
    frames = np.arange(1, len(joints))
    velocity = _window_mean(np.diff(joints, axis=0), frames - window - 1, frames + window - 1) * fps
    acceleration = _window_mean(np.diff(joints, n=2, axis=0), frames - window - 1, frames + window - 1) * fps**2
    horizontal = np.delete(velocity, UP, axis=-1)
    features = np.stack(
        (
            (horizontal**2).sum(axis=-1).mean(axis=0),
            (velocity[..., UP] ** 2).mean(axis=0),
            np.linalg.norm(acceleration, axis=-1).mean(axis=0),
        ),
        axis=-1,
    )
    return features.reshape(-1)


def _unit(vectors: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):  # a degenerate direction gives NaN: feature off
        return vectors / np.linalg.norm(vectors, axis=-1, keepdims=True)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", a, b)


def geometric_features(joints: np.ndarray, *, frame_time: float = 1.0 / 120.0) -> np.ndarray:
    """(32,) the fraction of frames 1..T−1 in which each of the AIST++ boolean pose relations holds.

    The 32 relations of Bailando's `manual_new.py` (from the AIST++ API's `manual.py`, itself a subset
    of Müller et al. 2005's relational features), in its order and with its thresholds: a multiple of
    the template's humerus, shoulder or hip width for distances and relative speeds, a range in degrees
    for angles. Kept as the reference code has them, so numbers compare with published ones:
    speeds use `frame_time` = 1/120 s whatever the clip's frame rate; the reference's "move" relation
    (its f_move(j1, j2, j3, j4)) measures the velocity of j3 relative to j1 along j1→j2 and ignores j4,
    so it is written here with the three joints it reads. Needs SMPL's first 22 joints; any further
    joints count only for the floor height (the lowest joint), as in the reference.
    """
    joints = _joints(joints, min_frames=2, min_joints=22)
    if not frame_time > 0:
        raise ValueError(f"frame_time must be positive, got {frame_time}")
    current, previous = joints[1:], joints[:-1]
    up = np.zeros(3)
    up[UP] = 1.0
    floor = np.zeros((len(current), 3))
    floor[:, UP] = current[..., UP].min(axis=1)

    def at(name: str) -> np.ndarray:
        return current[:, SMPL_JOINT_NAMES.index(name)]

    def velocity(point: str, origin: str) -> np.ndarray:
        """Velocity of `point` relative to `origin`, from the previous frame to this one."""
        p, o = SMPL_JOINT_NAMES.index(point), SMPL_JOINT_NAMES.index(origin)
        return ((current[:, p] - current[:, o]) - (previous[:, p] - previous[:, o])) / frame_time

    def move(origin: str, towards: str, point: str, threshold: float) -> np.ndarray:
        """`point` moves, relative to `origin`, towards `towards` faster than `threshold`."""
        return _dot(velocity(point, origin), _unit(at(towards) - at(origin))) > threshold

    def normal_move(a: str, b: str, c: str, point: str, threshold: float) -> np.ndarray:
        """`point` moves, relative to a, along the normal (c − a) × (b − a) faster than `threshold`."""
        return _dot(velocity(point, a), _unit(np.cross(at(c) - at(a), at(b) - at(a)))) > threshold

    def plane(a: str, b: str, c: str, point: str, threshold: float) -> np.ndarray:
        """`point` lies above the plane through a, b, c (normal (c − a) × (b − a)) by more than `threshold`."""
        return _dot(at(point) - at(a), _unit(np.cross(at(c) - at(a), at(b) - at(a)))) > threshold

    def normal_plane(normal: np.ndarray, anchor: np.ndarray, point: str, threshold: float) -> np.ndarray:
        """`point` lies above the plane through `anchor` with normal `normal` by more than `threshold`."""
        return _dot(at(point) - anchor, _unit(normal)) > threshold

    def angle(a: str, b: str, c: np.ndarray, d: np.ndarray, low: float, high: float) -> np.ndarray:
        """The angle between b − a and d − c lies strictly between `low` and `high` degrees."""
        cosine = np.clip(_dot(_unit(at(b) - at(a)), _unit(d - c)), -1.0, 1.0)
        degrees = np.degrees(np.arccos(cosine))
        return (degrees > low) & (degrees < high)

    def fast(point: str, threshold: float) -> np.ndarray:
        """`point` moves faster than `threshold`."""
        index = SMPL_JOINT_NAMES.index(point)
        return np.linalg.norm(current[:, index] - previous[:, index], axis=-1) / frame_time > threshold

    def joint_angle(a: str, b: str, c: str, d: str, low: float, high: float) -> np.ndarray:
        return angle(a, b, at(c), at(d), low, high)

    hl, sw, hw = HUMERUS, SHOULDER_WIDTH, HIP_WIDTH
    relations = [
        normal_move("neck", "right_hip", "left_hip", "right_wrist", 1.8 * hl),
        normal_move("neck", "left_hip", "right_hip", "left_wrist", 1.8 * hl),
        normal_plane(at("neck") - at("spine3"), at("neck"), "right_wrist", 0.2 * hl),
        normal_plane(at("neck") - at("spine3"), at("neck"), "left_wrist", 0.2 * hl),
        move("spine1", "spine3", "spine3", 1.8 * hl),  # the reference's f_move(belly, chest, chest, r wrist) ...
        move("spine1", "spine3", "spine3", 1.8 * hl),  # ... and (..., l wrist) both read the chest: one relation twice
        joint_angle("right_elbow", "right_shoulder", "right_elbow", "right_wrist", 0, 110),
        joint_angle("left_elbow", "left_shoulder", "left_elbow", "left_wrist", 0, 110),
        normal_plane(at("right_shoulder") - at("left_shoulder"), at("left_wrist"), "right_wrist", 2.5 * sw),
        move("left_wrist", "right_wrist", "right_wrist", 1.4 * hl),
        move("right_wrist", "pelvis", "left_wrist", 1.4 * hl),
        move("left_wrist", "pelvis", "right_wrist", 1.4 * hl),
        fast("right_wrist", 2.5 * hl),
        fast("left_wrist", 2.5 * hl),
        plane("pelvis", "left_hip", "left_foot", "right_ankle", 0.38 * hl),
        plane("pelvis", "right_hip", "right_foot", "left_ankle", 0.38 * hl),
        normal_plane(up, floor, "right_ankle", 1.2 * hl),
        normal_plane(up, floor, "left_ankle", 1.2 * hl),
        normal_plane(at("right_hip") - at("left_hip"), at("left_ankle"), "right_ankle", 2.1 * hw),
        joint_angle("right_knee", "right_hip", "right_knee", "right_ankle", 0, 110),
        joint_angle("left_knee", "left_hip", "left_knee", "left_ankle", 0, 110),
        fast("right_ankle", 2.5 * hl),
        fast("left_ankle", 2.5 * hl),
        joint_angle("neck", "pelvis", "right_shoulder", "right_elbow", 25, 180),
        joint_angle("neck", "pelvis", "left_shoulder", "left_elbow", 25, 180),
        joint_angle("neck", "pelvis", "right_hip", "right_knee", 50, 180),
        joint_angle("neck", "pelvis", "left_hip", "left_knee", 50, 180),
        plane("right_ankle", "neck", "left_ankle", "pelvis", 0.5 * hl),
        angle("neck", "pelvis", np.zeros(3), up, 70, 110),
        normal_plane(-up, floor, "right_wrist", -1.2 * hl),
        normal_plane(-up, floor, "left_wrist", -1.2 * hl),
        fast("pelvis", 2.3 * hl),
    ]
    return np.array([relation.mean() for relation in relations])


CONSTANT_STD = 1e-8
"""A reference feature whose std is at most this does not vary over the reference set."""


def varying_features(reference: np.ndarray) -> np.ndarray:
    """(D,) mask of the features that vary over the reference set (M, D): the ones a normalisation by its
    std can scale."""
    return np.asarray(reference, dtype=np.float64).std(axis=0) > CONSTANT_STD


def _normalised(features: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Bailando's `normalize`, features scaled by the reference set's mean and (population) std, over the
    features that vary in the reference. Bailando adds 1e-10 to the std instead; on a small reference set
    a geometric feature can be constant (no real dance moves its pelvis fast, say), and one generated dance
    that does then weighs 10¹⁰ times a real difference: FIDs of 10¹⁴ that measure nothing but that."""
    features, reference = np.asarray(features, dtype=np.float64), np.asarray(reference, dtype=np.float64)
    if features.ndim != 2 or reference.ndim != 2 or features.shape[1] != reference.shape[1]:
        raise ValueError(f"features must be (N, D) and reference (M, D), got {features.shape}, {reference.shape}")
    varying = varying_features(reference)
    if not varying.any():
        raise ValueError("no feature varies over the reference set: it cannot normalise anything")
    return (features[:, varying] - reference[:, varying].mean(axis=0)) / reference[:, varying].std(axis=0)


def _normalised_fid(generated: np.ndarray, real: np.ndarray) -> float:
    # Bailando's `calc_fid` is pytorch-fid's, with ε = 1e-5 for a singular covariance product.
    return fid(_normalised(generated, real), _normalised(real, real))


def _normalised_diversity(features: np.ndarray, reference: np.ndarray) -> float:
    normalised = _normalised(features, reference)
    if len(normalised) < 2:
        raise ValueError(f"need at least two samples, got {len(normalised)}")
    return float(pdist(normalised).mean())


def fid_k(generated: np.ndarray, real: np.ndarray) -> float:
    """FID_k: FID between kinetic features (N, 3J) of generated and real dances, both first normalised
    by the real set's per-dimension mean and std (Bailando's `quantized_metrics`)."""
    return _normalised_fid(generated, real)


def fid_g(generated: np.ndarray, real: np.ndarray) -> float:
    """FID_g: FID between geometric features (N, 32) of generated and real dances, normalised by the
    real set's mean and std (Bailando's `quantized_metrics`, where it is called FID_m)."""
    return _normalised_fid(generated, real)


def div_k(features: np.ndarray, *, reference: np.ndarray) -> float:
    """Div_k: mean Euclidean distance over all pairs of kinetic features (N, 3J), normalised by the
    real set `reference` (pass the real set itself for its own Div_k); Bailando's `calculate_avg_distance`."""
    return _normalised_diversity(features, reference)


def div_g(features: np.ndarray, *, reference: np.ndarray) -> float:
    """Div_g: mean Euclidean distance over all pairs of geometric features (N, 32), normalised by the
    real set `reference`; Bailando's `calculate_avg_distance` on its manual features."""
    return _normalised_diversity(features, reference)
