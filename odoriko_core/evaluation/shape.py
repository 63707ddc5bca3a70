"""Shape-awareness metrics of the paper's Table 4: gender accuracy, β-bin accuracy, β MAE and β PVE.

Frozen evaluators read gender and β off generated motion (section 4.3, appendix C); these functions
score their outputs against the shape the motion was generated for. The β bins are the appendix's:
PCA of the training βs to 3 dimensions, then K-means into 10 clusters by Euclidean distance, each β
taking its nearest centre. (The main text's "partitions each dimension into 10 bins" is read as
this one 10-way label per β, which is what the appendix builds and its classifier's 10-way head
predicts.) PCA and K-means are written out here so that the bins depend on numpy alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _betas(betas: np.ndarray, name: str) -> np.ndarray:
    betas = np.asarray(betas, dtype=np.float64)
    if betas.ndim != 2 or betas.shape[0] < 1:
        raise ValueError(f"{name} must be (N >= 1, B), got {betas.shape}")
    return betas


def _same_shape(pred: np.ndarray, true: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    pred, true = _betas(pred, "predicted betas"), _betas(true, "true betas")
    if pred.shape != true.shape:
        raise ValueError(f"predicted betas {pred.shape} and true betas {true.shape} differ in shape")
    return pred, true


def gender_accuracy(predicted: np.ndarray, true_is_male: np.ndarray) -> float:
    """Fraction of samples whose gender is read correctly. `predicted` (N,) holds the classifier's
    probability of male, or 0/1 labels (1 = male); it counts as male above 0.5, the two-way argmax."""
    predicted, true = np.asarray(predicted, dtype=np.float64), np.asarray(true_is_male)
    if predicted.ndim != 1 or predicted.shape != true.shape or len(predicted) == 0:
        raise ValueError(f"predicted and true_is_male must both be (N >= 1,), got {predicted.shape}, {true.shape}")
    if np.any((predicted < 0) | (predicted > 1)) or not np.isin(true, (0, 1)).all():
        raise ValueError("predicted must lie in [0, 1] and true_is_male be 0/1 (or bool)")
    return float(np.mean((predicted > 0.5) == true.astype(bool)))


def beta_mae(pred: np.ndarray, true: np.ndarray) -> float:
    """β MAE: mean absolute error over samples and coefficients of (N, B) shape vectors."""
    pred, true = _same_shape(pred, true)
    return float(np.abs(pred - true).mean())


def beta_pve(pred_betas: np.ndarray, true_betas: np.ndarray, shapedirs: np.ndarray) -> float:
    """β PVE: mean over samples and vertices of the distance between the rest-pose meshes
    v_template + shapedirs·β of the predicted and the true β (N, B), in the units of `shapedirs`
    (metres for SMPL; the paper's table does not state its unit).

    `shapedirs` (V, 3, B) is the body model's, as `odoriko_core.body` stores it, for the true gender:
    a β means something only in its own basis. The template is the same on both sides and cancels, so
    the distance is |shapedirs·(β_pred − β_true)| and the template is not needed.
    """
    pred, true = _same_shape(pred_betas, true_betas)
    shapedirs = np.asarray(shapedirs, dtype=np.float64)
    if shapedirs.ndim != 3 or shapedirs.shape[1] != 3 or shapedirs.shape[2] != pred.shape[1]:
        raise ValueError(f"shapedirs must be (V, 3, {pred.shape[1]}), got {shapedirs.shape}")
    # One sample at a time: a (N, V, 3) array of offsets would be gigabytes for a test set.
    return float(np.mean([np.linalg.norm(shapedirs @ difference, axis=1).mean() for difference in pred - true]))


@dataclass(frozen=True, eq=False)
class BetaBins:
    """Shape bins fitted to training βs: a PCA projection and K-means centres in its space."""

    mean: np.ndarray  # (B,) training mean
    components: np.ndarray  # (K, B) orthonormal principal directions, largest variance first
    centres: np.ndarray  # (C, K) cluster centres, ordered along the first principal direction

    def project(self, betas: np.ndarray) -> np.ndarray:
        """(N, K) principal coordinates of βs (N, B)."""
        betas = _betas(betas, "betas")
        if betas.shape[1] != self.mean.shape[0]:
            raise ValueError(f"betas must have {self.mean.shape[0]} coefficients, got {betas.shape}")
        return (betas - self.mean) @ self.components.T

    def assign(self, betas: np.ndarray) -> np.ndarray:
        """(N,) index of the nearest centre, by Euclidean distance in principal coordinates."""
        return _nearest(self.project(betas), self.centres)


def _nearest(points: np.ndarray, centres: np.ndarray) -> np.ndarray:
    return ((points[:, None] - centres[None]) ** 2).sum(axis=-1).argmin(axis=1)


def _kmeans_plus_plus(points: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """Arthur & Vassilvitskii 2007: the first centre uniformly, each next one with probability
    proportional to the squared distance to the nearest centre chosen so far."""
    centres = [points[rng.integers(len(points))]]
    for _ in range(1, count):
        squared = ((points[:, None] - np.array(centres)[None]) ** 2).sum(axis=-1).min(axis=1)
        total = squared.sum()
        centres.append(points[rng.choice(len(points), p=squared / total) if total > 0 else rng.integers(len(points))])
    return np.array(centres)


def _lloyd(points: np.ndarray, centres: np.ndarray, *, max_iter: int = 300) -> np.ndarray:
    """Lloyd's iterations until no point changes cluster; an emptied cluster keeps its centre."""
    labels = _nearest(points, centres)
    for _ in range(max_iter):
        centres = np.array(
            [points[labels == k].mean(axis=0) if np.any(labels == k) else centres[k] for k in range(len(centres))]
        )
        updated = _nearest(points, centres)
        if np.array_equal(updated, labels):
            break
        labels = updated
    return centres


def _inertia(points: np.ndarray, centres: np.ndarray) -> float:
    return float(((points - centres[_nearest(points, centres)]) ** 2).sum())


def _kmeans(points: np.ndarray, count: int, rng: np.random.Generator, *, restarts: int = 10) -> np.ndarray:
    """K-means centres: the best (least within-cluster sum of squares) of `restarts` Lloyd runs from
    k-means++ seeds, as scikit-learn's classic `n_init=10`."""
    runs = [_lloyd(points, _kmeans_plus_plus(points, count, rng)) for _ in range(restarts)]
    return min(runs, key=lambda centres: _inertia(points, centres))


def fit_beta_bins(
    train_betas: np.ndarray, *, num_components: int = 3, num_clusters: int = 10, seed: int = 0
) -> BetaBins:
    """The appendix's β bins: PCA of the training βs (N, B) to `num_components` dimensions (SVD of the
    centred data, each direction's sign fixed so its largest entry is positive) and K-means with
    `num_clusters` centres there, seeded by `seed`, so a seed gives the same bins every time."""
    betas = _betas(train_betas, "train_betas")
    if not 1 <= num_components <= betas.shape[1] or not 1 <= num_clusters <= len(betas):
        raise ValueError(
            f"need 1 <= num_components <= {betas.shape[1]} and 1 <= num_clusters <= {len(betas)}, "
            f"got {num_components}, {num_clusters}"
        )
    mean = betas.mean(axis=0)
    components = np.linalg.svd(betas - mean, full_matrices=False)[2][:num_components]
    components *= np.sign(components[np.arange(num_components), np.abs(components).argmax(axis=1)])[:, None]
    centres = _kmeans((betas - mean) @ components.T, num_clusters, np.random.default_rng(seed))
    return BetaBins(mean=mean, components=components, centres=centres[np.argsort(centres[:, 0])])


def beta_bin_accuracy(predicted_bins: np.ndarray, true_betas: np.ndarray, *, bins: BetaBins) -> float:
    """β-bin accuracy: fraction of samples whose predicted bin (N,) is the bin of their true β (N, B)."""
    predicted = np.asarray(predicted_bins)
    true_bins = bins.assign(true_betas)
    if predicted.shape != true_bins.shape:
        raise ValueError(f"predicted_bins must be ({len(true_bins)},), got {predicted.shape}")
    return float(np.mean(predicted == true_bins))
