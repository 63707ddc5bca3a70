"""Golden values for the evaluation metrics: hand-computed cases and independent closed forms."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from scipy.spatial.transform import Rotation

from odoriko_core.evaluation.dance import (
    HUMERUS,
    div_g,
    div_k,
    fid_g,
    fid_k,
    geometric_features,
    kinetic_features,
)
from odoriko_core.evaluation.distribution import (
    diversity,
    fid,
    frechet_distance,
    mm_dist,
    multimodality,
    r_precision,
)
from odoriko_core.evaluation.estimation import acceleration_error, mpjpe, pa_mpjpe, pve
from odoriko_core.evaluation.shape import beta_bin_accuracy, beta_mae, beta_pve, fit_beta_bins, gender_accuracy
from odoriko_core.motion.beats import beat_align_score
from odoriko_core.skeleton import SMPL_JOINT_NAMES


def _psd_sqrt(matrix: np.ndarray) -> np.ndarray:
    values, vectors = np.linalg.eigh(matrix)
    return (vectors * np.sqrt(np.clip(values, 0.0, None))) @ vectors.T


def _closed_form_frechet(mu1: np.ndarray, s1: np.ndarray, mu2: np.ndarray, s2: np.ndarray) -> float:
    """tr(Σ₁ + Σ₂ − 2(Σ₁^½ Σ₂ Σ₁^½)^½) + ‖μ₁ − μ₂‖², through symmetric eigendecompositions only."""
    root = _psd_sqrt(s1)
    return float(np.sum((mu1 - mu2) ** 2) + np.trace(s1 + s2 - 2.0 * _psd_sqrt(root @ s2 @ root)))


def _random_covariance(rng: np.random.Generator, dim: int) -> np.ndarray:
    a = rng.normal(size=(dim, dim))
    return a @ a.T + 0.5 * np.eye(dim)


# --- distribution -------------------------------------------------------------------------------


def test_frechet_distance_in_one_dimension_is_the_gap_in_means_and_stds() -> None:
    # (μ₁ − μ₂)² + (σ₁ − σ₂)² = 2² + (2 − 3)²
    assert frechet_distance(np.array([1.0]), np.array([[4.0]]), np.array([3.0]), np.array([[9.0]])) == pytest.approx(5)


def test_frechet_distance_matches_pytorch_fids_sqrtm_formula_for_non_commuting_covariances() -> None:
    """Where scipy's sqrtm(Σ₁Σ₂) is well defined (full-rank covariances), the symmetric form gives its value."""
    rng = np.random.default_rng(0)
    mu1, mu2 = rng.normal(size=4), rng.normal(size=4)
    s1, s2 = _random_covariance(rng, 4), _random_covariance(rng, 4)
    reference = np.sum((mu1 - mu2) ** 2) + np.trace(s1 + s2 - 2.0 * scipy.linalg.sqrtm(s1 @ s2).real)
    assert frechet_distance(mu1, s1, mu2, s2) == pytest.approx(reference, rel=1e-9)
    with pytest.raises(ValueError, match="covariances"):
        frechet_distance(mu1, s1, mu2[:3], s2)


def test_fid_of_gaussian_samples_approaches_the_distance_of_their_moments() -> None:
    rng = np.random.default_rng(1)
    mu1, mu2 = np.array([0.0, 1.0, -1.0]), np.array([0.5, 0.0, 0.0])
    s1, s2 = _random_covariance(rng, 3), _random_covariance(rng, 3)
    a = rng.multivariate_normal(mu1, s1, size=40_000)
    b = rng.multivariate_normal(mu2, s2, size=40_000)
    expected = _closed_form_frechet(mu1, s1, mu2, s2)
    assert fid(a, b) == pytest.approx(expected, rel=0.03)


def test_fid_of_a_set_with_itself_is_zero_even_when_its_covariance_is_singular() -> None:
    rng = np.random.default_rng(2)
    full = rng.normal(size=(200, 5))
    few = rng.normal(size=(6, 12))  # rank 5 < 12: Σ₁Σ₂ is singular, and sqrtm would go complex
    assert fid(full, full) == pytest.approx(0.0, abs=1e-8)
    assert fid(few, few) == pytest.approx(0.0, abs=1e-6)  # √ of rounding-sized eigenvalues
    other = rng.normal(size=(6, 12)) + 1.0
    assert np.isfinite(fid(few, other)) and fid(few, other) > 0
    with pytest.raises(ValueError, match="width"):
        fid(full, few)


def _simplex(edge: float, count: int) -> np.ndarray:
    """`count` points every two of which are `edge` apart: scaled standard basis vectors."""
    return np.eye(count) * edge / np.sqrt(2.0)


def test_diversity_of_a_regular_simplex_is_its_edge() -> None:
    points = _simplex(2.5, 6)
    # 300 pairs clamp to 6; every pair joins two different vertices.
    assert diversity(points, num_pairs=300, rng=np.random.default_rng(0)) == pytest.approx(2.5)
    rng_a, rng_b = np.random.default_rng(7), np.random.default_rng(7)
    cloud = np.random.default_rng(3).normal(size=(50, 4))
    assert diversity(cloud, num_pairs=20, rng=rng_a) == diversity(cloud, num_pairs=20, rng=rng_b)


def test_multimodality_averages_the_per_condition_spread() -> None:
    by_condition = [_simplex(1.0, 5), _simplex(3.0, 5) + 10.0]
    assert multimodality(by_condition, num_pairs=10, rng=np.random.default_rng(0)) == pytest.approx(2.0)
    with pytest.raises(ValueError, match="width"):
        multimodality([_simplex(1.0, 5), _simplex(1.0, 4)], rng=np.random.default_rng(0))


def test_r_precision_of_identical_embeddings_is_one() -> None:
    embeddings = np.random.default_rng(4).normal(size=(70, 8))
    assert np.array_equal(r_precision(embeddings, embeddings), [1.0, 1.0, 1.0])
    groups = np.arange(70) % 3
    assert np.array_equal(r_precision(embeddings, embeddings, distractor_groups=groups), [1.0, 1.0, 1.0])


def test_r_precision_and_mm_dist_of_a_hand_built_batch() -> None:
    motions = np.array([[0.0], [1.0], [10.0]])
    texts = np.array([[0.4], [0.9], [4.0]])
    # Text 0: distances 0.4, 0.6, 9.6 -> own first. Text 1: 0.9, 0.1, 9.1 -> own first.
    # Text 2: 4, 3, 6 -> own (10) third.
    precision = r_precision(texts, motions, top_k=3, batch_size=3, rng=np.random.default_rng(0))
    assert precision == pytest.approx([2 / 3, 2 / 3, 1.0])
    assert mm_dist(texts, motions) == pytest.approx((0.4 + 0.1 + 6.0) / 3)
    with pytest.raises(ValueError, match="same shape"):
        mm_dist(texts, motions[:2])


def test_r_precision_with_distractor_groups_ignores_same_family_pairs() -> None:
    """Two families far apart; inside one, each caption lies exactly on the next pair's motion, so a
    same-family distractor beats the true motion, while distractors of the other family never do."""
    offsets = np.linspace(0.0, 1.0, 6)[:, None] * np.array([[1.0, 0.0]])
    motions = np.concatenate((offsets, offsets + 100.0))
    texts = np.concatenate((np.roll(offsets, -1, axis=0) + 0.01, np.roll(offsets, -1, axis=0) + 100.01))
    groups = np.repeat([0, 1], 6)
    grouped = r_precision(texts, motions, top_k=1, batch_size=4, distractor_groups=groups)
    plain = r_precision(texts, motions, top_k=1, batch_size=4, rng=np.random.default_rng(0))
    assert grouped[0] == 1.0 and plain[0] < 1.0
    again = r_precision(texts, motions, top_k=1, batch_size=4, rng=np.random.default_rng(0))
    assert np.array_equal(plain, again)
    with pytest.raises(ValueError, match="other groups"):
        r_precision(texts, motions, batch_size=8, distractor_groups=groups)


# --- dance --------------------------------------------------------------------------------------


def test_kinetic_features_of_a_static_pose_are_zero() -> None:
    pose = np.random.default_rng(5).normal(size=(24, 3))
    features = kinetic_features(np.repeat(pose[None], 30, axis=0), fps=60.0)
    assert features.shape == (72,) and np.allclose(features, 0.0)


def test_kinetic_features_of_constant_velocity_and_constant_acceleration() -> None:
    fps, frames = 20.0, 40
    t = np.arange(frames) / fps
    velocity = np.array([0.3, -0.4, 0.2])  # m/s; horizontal speed 0.5, vertical 0.2
    joints = np.zeros((frames, 22, 3)) + (t[:, None] * velocity)[:, None]
    features = kinetic_features(joints, fps=fps).reshape(22, 3)
    assert np.allclose(features, [0.25, 0.04, 0.0])  # |v_h|², v_z², |a|
    falling = np.zeros((frames, 22, 3))
    falling[..., 2] = -0.5 * 9.81 * t[:, None] ** 2
    assert np.allclose(kinetic_features(falling, fps=fps).reshape(22, 3)[:, 2], 9.81)
    with pytest.raises(ValueError, match="joints must be"):
        kinetic_features(joints[:2], fps=fps)


def _standing() -> np.ndarray:
    """A stick body in SMPL's joint order, z-up, facing +y, arms hanging (metres)."""
    positions = {
        "pelvis": (0.0, 0.0, 0.95),
        "left_hip": (-0.09, 0.0, 0.88),
        "right_hip": (0.09, 0.0, 0.88),
        "spine1": (0.0, 0.0, 1.05),
        "left_knee": (-0.1, 0.02, 0.5),
        "right_knee": (0.1, 0.02, 0.5),
        "spine2": (0.0, 0.0, 1.18),
        "left_ankle": (-0.1, 0.0, 0.08),
        "right_ankle": (0.1, 0.0, 0.08),
        "spine3": (0.0, 0.0, 1.25),
        "left_foot": (-0.1, 0.12, 0.02),
        "right_foot": (0.1, 0.12, 0.02),
        "neck": (0.0, 0.0, 1.45),
        "left_collar": (-0.08, 0.0, 1.4),
        "right_collar": (0.08, 0.0, 1.4),
        "head": (0.0, 0.02, 1.6),
        "left_shoulder": (-0.19, 0.0, 1.4),
        "right_shoulder": (0.19, 0.0, 1.4),
        "left_elbow": (-0.22, 0.0, 1.13),
        "right_elbow": (0.22, 0.0, 1.13),
        "left_wrist": (-0.23, 0.03, 0.88),
        "right_wrist": (0.23, 0.03, 0.88),
    }
    return np.array([positions[name] for name in SMPL_JOINT_NAMES[:22]])


# Positions of relations in `geometric_features`: those that need a speed, and three pose relations.
SPEED_RELATIONS = [0, 1, 4, 5, 9, 10, 11, 12, 13, 21, 22, 31]
FAST_RELATIONS = [12, 13, 21, 22, 31]  # wrists, ankles, root faster than 2.5, 2.5, 2.3 humerus per 1/120 s
TORSO_HORIZONTAL, RIGHT_HAND_LOW = 28, 29


def test_geometric_features_of_static_and_moving_poses() -> None:
    standing = np.repeat(_standing()[None], 10, axis=0)
    features = geometric_features(standing)
    assert features.shape == (32,) and np.all(features[SPEED_RELATIONS] == 0.0)
    assert features[TORSO_HORIZONTAL] == 0.0 and features[RIGHT_HAND_LOW] == 0.0
    # Lying on the back: the torso is horizontal. Crouching with the right hand on the floor: hand low.
    lying = Rotation.from_euler("x", -90, degrees=True).apply(_standing())
    assert geometric_features(np.repeat(lying[None], 10, axis=0))[TORSO_HORIZONTAL] == 1.0
    reaching = standing.copy()
    reaching[:, SMPL_JOINT_NAMES.index("right_wrist"), 2] = 0.1  # 0.02 m over the feet, < 1.2 humerus
    assert geometric_features(reaching)[RIGHT_HAND_LOW] == 1.0
    # The whole body gliding 1 cm a frame: every joint is "fast" (> 2.5 humerus / 120 per frame), and
    # the speed relations between joints stay off, as nothing moves relative to anything else.
    assert 0.01 > 2.5 * HUMERUS / 120
    gliding = standing + np.arange(10)[:, None, None] * np.array([0.0, 0.01, 0.0])
    moved = geometric_features(gliding)
    assert np.all(moved[FAST_RELATIONS] == 1.0)
    assert np.all(moved[sorted(set(SPEED_RELATIONS) - set(FAST_RELATIONS))] == 0.0)


def test_geometric_features_do_not_depend_on_heading_or_position() -> None:
    rng = np.random.default_rng(6)
    clip = _standing()[None] + np.cumsum(rng.normal(scale=0.02, size=(60, 22, 3)), axis=0)
    turned = Rotation.from_euler("z", 1.3).apply(clip.reshape(-1, 3)).reshape(clip.shape) + [2.0, -1.0, 0.3]
    assert np.array_equal(geometric_features(clip), geometric_features(turned))
    with pytest.raises(ValueError, match="J >= 22"):
        geometric_features(clip[:, :20])


def test_fid_k_and_div_k_normalise_by_the_real_set() -> None:
    real, generated = np.array([[0.0], [2.0]]), np.array([[1.0], [5.0]])
    # By the real mean 1 and (population) std 1: real -> [-1, 1], generated -> [0, 4];
    # FID = (0 − 2)² + (√2 − √8)² = 6.
    assert fid_k(generated, real) == pytest.approx(6.0)
    assert fid_k(1000.0 * generated, 1000.0 * real) == pytest.approx(6.0)
    # [1, 3, 5] -> [0, 2, 4]: pairwise distances 2, 4, 2.
    assert div_k(np.array([[1.0], [3.0], [5.0]]), reference=real) == pytest.approx(8 / 3)


def test_a_feature_constant_over_the_real_set_is_left_out_of_the_normalised_metrics() -> None:
    """Bailando's std + 1e-10 would scale the second column's 0.1 by 10¹⁰: an FID of 10¹⁸ from one flag."""
    real, generated = np.array([[0.0, 0.0], [2.0, 0.0]]), np.array([[1.0, 0.1], [5.0, 0.0]])
    assert fid_g(generated, real) == pytest.approx(6.0)  # the first column's, as in the test above
    assert div_g(np.array([[1.0, 0.3], [3.0, 0.0], [5.0, 0.0]]), reference=real) == pytest.approx(8 / 3)
    with pytest.raises(ValueError, match="no feature varies"):
        fid_g(generated, np.zeros((3, 2)))


def test_beat_align_score_of_coinciding_and_offset_beats() -> None:
    beats = np.array([5, 17, 30])
    assert beat_align_score(beats, beats) == 1.0 and beat_align_score(beats, beats, over="motion") == 1.0
    music, motion = np.array([10, 20, 30]), np.array([10, 23])
    # Over music beats, nearest motion beats are 0, 3 and 7 frames away; over motion beats 0 and 3.
    assert beat_align_score(motion, music) == pytest.approx((1 + np.exp(-9 / 18) + np.exp(-49 / 18)) / 3)
    assert beat_align_score(motion, music, over="motion") == pytest.approx((1 + np.exp(-9 / 18)) / 2)
    with pytest.raises(ValueError, match="over"):
        beat_align_score(motion, music, over="both")  # type: ignore[arg-type]


# --- estimation ---------------------------------------------------------------------------------


def test_pa_mpjpe_of_a_similar_copy_is_zero_but_mpjpe_is_not() -> None:
    rng = np.random.default_rng(8)
    target = rng.normal(size=(5, 24, 3))
    rotations = Rotation.random(5, random_state=9).as_matrix()
    pred = 1.7 * np.einsum("tij,tnj->tni", rotations, target) + rng.normal(size=(5, 1, 3))
    assert pa_mpjpe(pred, target) == pytest.approx(0.0, abs=1e-10)
    assert mpjpe(pred, target) > 0.1
    # A mirror image is not a similarity: the fit may not reflect.
    assert pa_mpjpe(target * np.array([-1.0, 1.0, 1.0]), target) > 0.1


def test_mpjpe_is_root_relative() -> None:
    target = np.zeros((3, 4, 3))
    target[:, 1:, 2] = [0.1, 0.2, 0.3]
    pred = target.copy()
    pred[:, 3] += [0.03, 0.04, 0.0]  # one joint of four 5 cm off
    assert mpjpe(pred, target) == pytest.approx(0.05 / 4)
    shifted = pred + np.array([1.0, 2.0, 2.0])  # a root translation of 3 m is not an error
    assert mpjpe(shifted, target) == pytest.approx(0.05 / 4)
    assert mpjpe(target + np.array([1.0, 2.0, 2.0]), target, root=None) == pytest.approx(3.0)
    with pytest.raises(ValueError, match="root"):
        mpjpe(pred, target, root=7)
    with pytest.raises(ValueError, match="same|both"):
        mpjpe(pred, target[:, :3])


def test_acceleration_error_of_velocity_and_quadratic_offsets() -> None:
    rng = np.random.default_rng(10)
    target = rng.normal(size=(12, 24, 3))
    t = np.arange(12, dtype=np.float64)[:, None, None]
    assert acceleration_error(target + 0.02 * t * np.array([1.0, -2.0, 0.5]), target, root=None) == pytest.approx(
        0.0, abs=1e-12
    )
    c = np.array([0.003, 0.0, 0.004])  # second difference of ½ c t² is c: |c| = 5 mm/frame²
    assert acceleration_error(target + 0.5 * c * t**2, target, root=None) == pytest.approx(0.005)
    # Centred on the root, an offset shared by every joint is no error; on one joint of 24 it is 1/24.
    assert acceleration_error(target + 0.5 * c * t**2, target) == pytest.approx(0.0, abs=1e-12)
    one = target.copy()
    one[:, 5] += 0.5 * c * t[:, 0] ** 2
    assert acceleration_error(one, target) == pytest.approx(0.005 / 24)


def test_pve_centres_meshes_on_their_own_root_joint() -> None:
    rng = np.random.default_rng(11)
    vertices, joints = rng.normal(size=(4, 50, 3)), rng.normal(size=(4, 24, 3))
    shift = np.array([0.0, 0.3, 0.4])
    assert pve(vertices, vertices) == 0.0
    assert pve(vertices + shift, vertices) == pytest.approx(0.5)
    assert pve(vertices + shift, vertices, pred_joints=joints + shift, target_joints=joints) == pytest.approx(0.0)
    with pytest.raises(ValueError, match="both"):
        pve(vertices, vertices, pred_joints=joints)


# --- shape --------------------------------------------------------------------------------------


def test_gender_accuracy_from_probabilities_and_labels() -> None:
    true = np.array([1, 0, 0, 0])
    assert gender_accuracy(np.array([0.9, 0.2, 0.6, 0.4]), true) == 0.75
    assert gender_accuracy(np.array([1, 0, 1, 0]), true.astype(bool)) == 0.75
    with pytest.raises(ValueError, match="0, 1"):
        gender_accuracy(np.array([1.5, 0.0, 0.0, 0.0]), true)


def test_beta_mae_and_beta_pve() -> None:
    assert beta_mae(np.array([[1.0, 2.0], [0.0, 0.0]]), np.array([[0.0, 0.0], [0.0, 1.0]])) == pytest.approx(1.0)
    shapedirs = np.random.default_rng(12).normal(size=(4, 3, 10))
    shapedirs[:, :, 2] = [[0.01, 0.0, 0.0], [0.0, 0.02, 0.0], [0.0, 0.0, 0.03], [0.03, 0.04, 0.0]]
    betas = np.random.default_rng(13).normal(size=(3, 10))
    assert beta_pve(betas, betas, shapedirs) == 0.0
    moved = betas.copy()
    moved[:, 2] += 2.0  # vertices move 2 × (0.01, 0.02, 0.03, 0.05)
    assert beta_pve(moved, betas, shapedirs) == pytest.approx(2.0 * (0.01 + 0.02 + 0.03 + 0.05) / 4)
    with pytest.raises(ValueError, match="shapedirs"):
        beta_pve(moved, betas, shapedirs[:, :, :8])


def test_beta_bins_recover_well_separated_clusters() -> None:
    rng = np.random.default_rng(14)
    centres_3d = np.array([[x, y, z] for x in (-6, 0, 6) for y in (-4, 4) for z in (-2, 2)][:10], dtype=np.float64)
    basis = np.linalg.qr(rng.normal(size=(10, 3)))[0]  # an orthonormal 3-D subspace of β space
    truth = np.repeat(np.arange(10), 30)
    betas = centres_3d[truth] @ basis.T + 0.05 * rng.normal(size=(300, 10))
    bins = fit_beta_bins(betas, seed=0)
    labels = bins.assign(betas)
    # Every true cluster is one bin, and no two share a bin.
    assert all(len(set(labels[truth == k])) == 1 for k in range(10)) and len(set(labels)) == 10
    assert np.allclose(bins.components @ bins.components.T, np.eye(3))
    again = fit_beta_bins(betas, seed=0)
    assert np.array_equal(again.centres, bins.centres) and np.array_equal(again.components, bins.components)
    assert beta_bin_accuracy(labels, betas, bins=bins) == 1.0
    assert beta_bin_accuracy((labels + 1) % 10, betas, bins=bins) == 0.0
    with pytest.raises(ValueError, match="num_clusters"):
        fit_beta_bins(betas[:5])
