"""Feature-space metrics of generated motion: FID, Diversity, MultiModality, R-Precision and MM-Dist.

These are the text-to-motion metrics of Guo et al. 2022 ("Generating Diverse and Natural 3D Human
Motions from Text", CVPR; the HumanML3D protocol MDM and its successors report), computed on the
embeddings of a frozen motion/text evaluator. The dance metrics (`dance.py`) reuse the Fréchet distance
on kinetic and geometric features, as Bailando and LODGE do.

Every function takes plain arrays, features (N, D) one row per sample, and returns a float (or an
array of accuracies); randomness comes only from the `rng` passed in, so a seed fixes the result.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def _features(features: np.ndarray, name: str, *, min_rows: int = 2) -> np.ndarray:
    features = np.asarray(features, dtype=np.float64)
    if features.ndim != 2 or features.shape[0] < min_rows:
        raise ValueError(f"{name} must be (N >= {min_rows}, D), got {features.shape}")
    return features


def _paired(first: np.ndarray, second: np.ndarray, names: tuple[str, str]) -> tuple[np.ndarray, np.ndarray]:
    first, second = _features(first, names[0], min_rows=1), _features(second, names[1], min_rows=1)
    if first.shape != second.shape:
        raise ValueError(f"{names[0]} {first.shape} and {names[1]} {second.shape} must be the same shape")
    return first, second


def _psd_sqrt(matrix: np.ndarray) -> np.ndarray:
    """Square root of a symmetric positive semi-definite matrix; rounding's negative eigenvalues are 0."""
    values, vectors = np.linalg.eigh((matrix + matrix.T) / 2)
    return (vectors * np.sqrt(values.clip(min=0.0))) @ vectors.T


def frechet_distance(mu1: np.ndarray, sigma1: np.ndarray, mu2: np.ndarray, sigma2: np.ndarray) -> float:
    """Fréchet distance ‖μ₁ − μ₂‖² + tr(Σ₁ + Σ₂ − 2(Σ₁Σ₂)^½) between two Gaussians (Heusel et al. 2017).

    pytorch-fid (which Guo et al.'s and Bailando's code copy) takes scipy's `sqrtm(Σ₁Σ₂)`, a
    non-symmetric product whose square root turns complex when there are fewer samples than dimensions
    (Bailando's copy then disables pytorch-fid's check on the imaginary part). The trace needs no such
    root: Σ₁Σ₂ is similar to the symmetric S = Σ₁^½ Σ₂ Σ₁^½, so tr (Σ₁Σ₂)^½ = tr S^½, which `eigh`
    computes exactly for any positive semi-definite pair — the same value where sqrtm is well defined.
    """
    mu1, mu2 = (np.atleast_1d(np.asarray(mu, dtype=np.float64)) for mu in (mu1, mu2))
    sigma1, sigma2 = (np.atleast_2d(np.asarray(sigma, dtype=np.float64)) for sigma in (sigma1, sigma2))
    dim = mu1.shape[0]
    if mu1.shape != (dim,) or mu2.shape != (dim,) or sigma1.shape != (dim, dim) or sigma2.shape != (dim, dim):
        raise ValueError(
            f"means must be (D,) and covariances (D, D) with one D, got {mu1.shape}, {sigma1.shape}, "
            f"{mu2.shape}, {sigma2.shape}"
        )
    root1 = _psd_sqrt(sigma1)
    cross = np.trace(_psd_sqrt(root1 @ sigma2 @ root1))
    diff = mu1 - mu2
    return float(diff @ diff + np.trace(sigma1) + np.trace(sigma2) - 2.0 * cross)


def fid(features_a: np.ndarray, features_b: np.ndarray) -> float:
    """FID between two feature sets (N, D): the Fréchet distance of their sample means and covariances
    (np.cov, N − 1 normalisation), as in Guo et al.'s `calculate_activation_statistics`."""
    features_a, features_b = _features(features_a, "features_a"), _features(features_b, "features_b")
    if features_a.shape[1] != features_b.shape[1]:
        raise ValueError(f"feature sets differ in width: {features_a.shape} vs {features_b.shape}")
    return frechet_distance(
        features_a.mean(axis=0),
        np.cov(features_a, rowvar=False),
        features_b.mean(axis=0),
        np.cov(features_b, rowvar=False),
    )


def _random_pairs(count: int, num_pairs: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """min(num_pairs, count) pairs of two different rows; each first row at most once."""
    first = rng.choice(count, size=min(num_pairs, count), replace=False)
    second = (first + rng.integers(1, count, size=len(first))) % count
    return first, second


def _mean_pair_distance(features: np.ndarray, num_pairs: int, rng: np.random.Generator) -> float:
    first, second = _random_pairs(len(features), num_pairs, rng)
    return float(np.linalg.norm(features[first] - features[second], axis=1).mean())


def diversity(features: np.ndarray, *, num_pairs: int = 300, rng: np.random.Generator) -> float:
    """Diversity: the mean Euclidean distance between `num_pairs` random pairs of samples (N, D).

    Guo et al. draw 300 pairs (their `diversity_times`) from all generated samples and require N > 300;
    here a smaller set uses N pairs. Guo et al. draw the two index lists independently, so a sample can
    be paired with itself (distance 0), which lowers the expectation by a factor (N − 1)/N — nothing at
    their N, a bias on a small set — so here the two samples of a pair always differ.
    """
    features = _features(features, "features")
    if num_pairs < 1:
        raise ValueError(f"num_pairs must be positive, got {num_pairs}")
    return _mean_pair_distance(features, num_pairs, rng)


def multimodality(
    features_by_condition: Sequence[np.ndarray] | np.ndarray, *, num_pairs: int = 10, rng: np.random.Generator
) -> float:
    """MultiModality: per condition, the mean distance between `num_pairs` random pairs of the samples
    generated for it ((S_c, D) each), averaged over conditions.

    Guo et al. generate 30 samples for each of 100 captions and draw 10 pairs; the pairs are drawn as in
    `diversity` (two different samples, at most S_c pairs for a condition with fewer samples).
    """
    if len(features_by_condition) == 0:
        raise ValueError("need at least one condition")
    if num_pairs < 1:
        raise ValueError(f"num_pairs must be positive, got {num_pairs}")
    groups = [_features(group, f"features_by_condition[{i}]") for i, group in enumerate(features_by_condition)]
    if len({group.shape[1] for group in groups}) != 1:
        raise ValueError(f"conditions differ in feature width: {[group.shape for group in groups]}")
    return float(np.mean([_mean_pair_distance(group, num_pairs, rng) for group in groups]))


_CHUNK = 256  # texts ranked at once: bounds the (chunk, batch_size - 1, D) array of differences


def _distractors(
    count: int, batch_size: int, distractor_groups: np.ndarray | None, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """(queries (Q,), distractors (Q, batch_size − 1)): the pairs each text is ranked against."""
    if distractor_groups is None:
        if count < batch_size:
            raise ValueError(f"need at least batch_size = {batch_size} pairs, got {count}")
        batches = rng.permutation(count)[: count - count % batch_size].reshape(-1, batch_size)
        others = ~np.eye(batch_size, dtype=bool)
        distractors = np.stack([np.broadcast_to(batch, (batch_size, batch_size))[others] for batch in batches])
        return batches.reshape(-1), distractors.reshape(-1, batch_size - 1)
    groups = np.asarray(distractor_groups)
    if groups.shape != (count,):
        raise ValueError(f"distractor_groups must be ({count},), got {groups.shape}")
    distractors = np.empty((count, batch_size - 1), dtype=np.int64)
    for query in range(count):
        candidates = np.flatnonzero(groups != groups[query])
        if len(candidates) < batch_size - 1:
            raise ValueError(
                f"pair {query} (group {groups[query]}) has {len(candidates)} pairs of other groups, "
                f"need {batch_size - 1}"
            )
        distractors[query] = rng.choice(candidates, size=batch_size - 1, replace=False)
    return np.arange(count), distractors


def r_precision(
    text_embeddings: np.ndarray,
    motion_embeddings: np.ndarray,
    *,
    top_k: int = 3,
    batch_size: int = 32,
    distractor_groups: np.ndarray | None = None,
    rng: np.random.Generator | None = None,
) -> np.ndarray:
    """R-Precision (top_k,): the fraction of texts whose own motion is among the k nearest (Euclidean)
    of `batch_size` candidate motions, for k = 1..top_k. Row i of both (N, D) arrays is a matched pair.

    Guo et al.'s protocol: shuffle the pairs, cut them into batches of 32 (an incomplete last batch is
    dropped, as their DataLoader does), and rank each batch's 32 motions for each of its texts.

    `distractor_groups` (N,) labels each pair, e.g. with its action family. Given, every text (none is
    dropped) is ranked against its own motion and `batch_size` − 1 distractors drawn without
    replacement from the pairs of *other* groups —
    a choice of this project, not Guo et al.'s: our corpus has 17 action families, so a batch of 32
    nearly always holds captions of the text's own family whose motions are correct answers too, and
    counting them as misses would measure family collisions instead of text–motion alignment.

    A distractor as near as the text's own motion does not push it down (ties go to the true motion).
    `rng` (default: `np.random.default_rng(0)`) drives the shuffle or the distractor draw.
    """
    text, motion = _paired(text_embeddings, motion_embeddings, ("text_embeddings", "motion_embeddings"))
    if batch_size < 2 or not 1 <= top_k <= batch_size:
        raise ValueError(f"need batch_size >= 2 and 1 <= top_k <= batch_size, got {batch_size}, {top_k}")
    queries, distractors = _distractors(
        len(text), batch_size, distractor_groups, np.random.default_rng(0) if rng is None else rng
    )
    own = np.linalg.norm(text[queries] - motion[queries], axis=1)
    closer = np.empty(len(queries), dtype=np.int64)  # distractors nearer the text than its own motion
    for start in range(0, len(queries), _CHUNK):
        block = slice(start, start + _CHUNK)
        distance = np.linalg.norm(motion[distractors[block]] - text[queries[block], None], axis=-1)
        closer[block] = (distance < own[block, None]).sum(axis=1)
    return np.array([np.mean(closer < k) for k in range(1, top_k + 1)])


def mm_dist(text_embeddings: np.ndarray, motion_embeddings: np.ndarray) -> float:
    """MM-Dist (Guo et al.'s "matching score"): the mean Euclidean distance between each text embedding
    and its own motion's, rows of the two (N, D) arrays being matched pairs (all of them; Guo et al.
    average over the pairs of their full R-Precision batches)."""
    text, motion = _paired(text_embeddings, motion_embeddings, ("text_embeddings", "motion_embeddings"))
    return float(np.linalg.norm(text - motion, axis=1).mean())
