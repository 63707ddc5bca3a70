"""How much of gender and β the estimator's proportion features hold: off-the-shelf classifiers and
regressors fitted on the training clips' features, scored on the evaluation's held-out clips.

The estimator reads each window's 2D body proportions (`odoriko_core/model/proportions.py`) beside the
keypoint tokens. If a plain fit on those features alone scores no better than the estimator, a better
shape estimate needs more than those ratios: keypoints are box-normalised, so the body's overall size
(β0) is not in them. Time is: the corpus's cadence follows leg length (ℓ^−½), so the fits are also run
with each clip's gait rhythm added (`gait_features`: the dominant frequency, its share of the spectrum and
the amplitude of the ankles' and wrists' separation and of the hips' height, and the hips' speed, all over
the torso's length). The held-out clips are the protocol's (`heldout_samples`), encoded as the pipeline
encodes keypoints, so the scores sit beside the estimation rows of docs/results.md. The estimator sees
windows, not clips, so the last fits are trained on the training windows' proportions (16–64 frames, as
`odoriko train` cuts them) and read each held-out clip window by window as `Odoriko.estimate` does: the
male probability averaged over its 64-frame windows, weighted by length.

    python benchmarks/probes/shape_from_proportions.py --prepared runs/corpus/prepared.safetensors
"""

from __future__ import annotations

import argparse
import json
import warnings
from pathlib import Path

import numpy as np
import torch
from safetensors import safe_open
from sklearn.base import clone
from sklearn.ensemble import HistGradientBoostingClassifier, HistGradientBoostingRegressor
from sklearn.exceptions import ConvergenceWarning
from sklearn.linear_model import LogisticRegression, Ridge
from sklearn.multioutput import MultiOutputRegressor
from sklearn.neighbors import KNeighborsClassifier, KNeighborsRegressor
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from odoriko_core.body.build import BETA_NAMES
from odoriko_core.conditions.keypoints import KeypointEncoder
from odoriko_core.diffusion.windows import estimation_window_starts
from odoriko_core.evaluation.demo_protocol import ProtocolConfig, heldout_samples
from odoriko_core.model.proportions import NUM_PROPORTIONS, keypoint_proportions
from odoriko_core.motion import MOTION_FPS
from odoriko_core.skeleton import OPENPOSE18_NAMES
from odoriko_core.training import TrainConfig

JOINT = {name: index for index, name in enumerate(OPENPOSE18_NAMES)}


def features(tokens: torch.Tensor) -> np.ndarray:
    """The estimator's proportion features of a whole clip's (T, 54) keypoint tokens."""
    return keypoint_proportions(tokens[None].float(), torch.ones(1, len(tokens), dtype=torch.bool))[0].numpy()


def gait_features(tokens: torch.Tensor) -> np.ndarray:
    """A clip's rhythm and reach from its (T, 54) keypoint tokens: per signal the dominant frequency (Hz),
    its share of the spectrum and its standard deviation over the torso; then the hips' mean speed."""
    joints = tokens.float().unflatten(-1, (len(OPENPOSE18_NAMES), 3))[..., :2].numpy()
    hips = (joints[:, JOINT["left_hip"]] + joints[:, JOINT["right_hip"]]) / 2
    torso = float(np.linalg.norm(joints[:, JOINT["neck"]] - hips, axis=1).mean()) + 1e-6
    ankles = joints[:, JOINT["left_ankle"]] - joints[:, JOINT["right_ankle"]]
    wrists = joints[:, JOINT["left_wrist"]] - joints[:, JOINT["right_wrist"]]
    window = np.hanning(len(joints))
    padded = max(256, len(joints))
    frequencies = np.fft.rfftfreq(padded, d=1.0 / MOTION_FPS)
    cells = []
    for signal in (ankles[:, 0], ankles[:, 1], wrists[:, 0], hips[:, 1]):
        centred = signal - signal.mean()
        spectrum = np.abs(np.fft.rfft(centred * window, n=padded))
        spectrum[0] = 0.0
        peak = int(spectrum.argmax())
        cells += [frequencies[peak], spectrum[peak] / (spectrum.sum() + 1e-9), centred.std() / torso]
    cells.append(float(np.linalg.norm(np.diff(hips, axis=0), axis=1).mean()) * MOTION_FPS / torso)
    return np.array(cells)


def clip_features(tokens: torch.Tensor) -> np.ndarray:
    """The proportions, then the gait rhythm (`gait_features`)."""
    return np.concatenate([features(tokens), gait_features(tokens)])


def across_features(features: np.ndarray) -> np.ndarray:
    """Each row standardised across its own features, as `nn.LayerNorm` without affine does."""
    return (features - features.mean(axis=1, keepdims=True)) / np.sqrt(features.var(axis=1, keepdims=True) + 1e-5)


TRAINING_WINDOWS_PER_CLIP = 4
WINDOW_FRAMES = (TrainConfig().estimation_min_frames, TrainConfig().estimation_max_frames)


def training_set(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Features, gender (1 = male) and β of every prepared training clip with keypoints; then the
    proportions and gender of `TRAINING_WINDOWS_PER_CLIP` random windows of each, as long as `odoriko train`
    cuts them (`WINDOW_FRAMES`)."""
    rows, genders, betas, windows, window_genders = [], [], [], [], []
    rng = np.random.default_rng(0)
    with safe_open(str(path), framework="pt") as handle:
        names = set(handle.keys())  # noqa: SIM118 - safe_open API
        for index, entry in enumerate(json.loads((handle.metadata() or {})["samples"])):
            if f"s{index}.keypoints" not in names:
                continue
            tokens = handle.get_tensor(f"s{index}.keypoints")
            rows.append(clip_features(tokens))
            genders.append(entry["gender"])
            betas.append(handle.get_tensor(f"s{index}.betas").numpy())
            for _ in range(TRAINING_WINDOWS_PER_CLIP):
                length = min(int(rng.integers(WINDOW_FRAMES[0], WINDOW_FRAMES[1] + 1)), len(tokens))
                start = int(rng.integers(0, len(tokens) - length + 1))
                windows.append(features(tokens[start : start + length]))
                window_genders.append(entry["gender"])
    return np.stack(rows), np.array(genders), np.stack(betas), np.stack(windows), np.array(window_genders)


def windowed_male_probability(classifier: object, tokens: torch.Tensor) -> float:
    """A clip read as `Odoriko.estimate` reads it: the length-weighted mean over its estimation windows."""
    total = weight = 0.0
    longest = WINDOW_FRAMES[1]
    for start in estimation_window_starts(len(tokens), window=longest):
        window = tokens[start : start + longest]
        total += float(classifier.predict_proba(features(window)[None])[0, 1]) * len(window)  # type: ignore[attr-defined]
        weight += len(window)
    return total / weight


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--prepared", type=Path, required=True, help="a corpus's prepared.safetensors (odoriko train)")
    parser.add_argument("--clips", type=int, default=48, help="held-out clips (the quick protocol's 48)")
    args = parser.parse_args()
    torch.set_num_threads(1)

    train_x, train_gender, train_betas, window_x, window_gender = training_set(args.prepared)
    encoder = KeypointEncoder()
    samples = [sample for _, sample in zip(range(args.clips), heldout_samples(ProtocolConfig()), strict=False)]
    test_tokens = [encoder.encode_array(sample.keypoints_2d).tokens for sample in samples]
    test_x = np.stack([clip_features(tokens) for tokens in test_tokens])
    test_gender = np.array([int(sample.clip.shape.gender == "male") for sample in samples])
    test_betas = np.stack([sample.clip.shape.betas_array() for sample in samples])

    print(f"{len(train_x)} training clips, {len(samples)} held-out clips ({test_gender.mean():.3f} male)\n")
    components = " | ".join(f"β{i} {name}" for i, name in enumerate(BETA_NAMES))
    print(f"| fit | gender accuracy | β MAE | {components} |")
    print("|---|---:|---:|" + "---:|" * len(BETA_NAMES))
    majority = int(train_gender.mean() >= 0.5)
    linear = (LogisticRegression(max_iter=2000), Ridge(alpha=1.0))
    boosted = (HistGradientBoostingClassifier(), MultiOutputRegressor(HistGradientBoostingRegressor()))
    proportions_only = slice(0, NUM_PROPORTIONS)
    fits = {
        "training mean (majority gender, mean β)": (None, None, proportions_only),
        "logistic / ridge regression": (linear, None, proportions_only),
        "the same, each clip's features first LayerNorm-ed across them (the estimator's older scaling)": (
            linear,
            across_features,
            proportions_only,
        ),
        "25 nearest neighbours": ((KNeighborsClassifier(25), KNeighborsRegressor(25)), None, proportions_only),
        "gradient-boosted trees": (boosted, None, proportions_only),
        "logistic / ridge regression, with the gait rhythm": (linear, None, slice(None)),
        "gradient-boosted trees, with the gait rhythm": (boosted, None, slice(None)),
    }
    for name, (fit, rescale, columns) in fits.items():
        if fit is None:
            gender, betas = np.full(len(samples), majority), np.broadcast_to(train_betas.mean(axis=0), test_betas.shape)
        else:
            fit_x, score_x = train_x[:, columns], test_x[:, columns]
            if rescale is not None:
                fit_x, score_x = rescale(fit_x), rescale(score_x)
            classifier, regressor = (make_pipeline(StandardScaler(), clone(model)) for model in fit)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ConvergenceWarning)
                gender = classifier.fit(fit_x, train_gender).predict(score_x)
                betas = regressor.fit(fit_x, train_betas).predict(score_x)
        per_beta = np.abs(betas - test_betas).mean(axis=0)
        cells = " | ".join(f"{value:.2f}" for value in per_beta)
        print(f"| {name} | {(gender == test_gender).mean():.3f} | {per_beta.mean():.3f} | {cells} |")
    windowed = {"logistic regression": linear[0], "gradient-boosted trees": boosted[0]}
    for name, model in windowed.items():
        classifier = make_pipeline(StandardScaler(), clone(model)).fit(window_x, window_gender)
        male = np.array([windowed_male_probability(classifier, tokens) for tokens in test_tokens])
        accuracy = ((male >= 0.5) == test_gender).mean()
        print(
            f"| {name} on the training windows, each clip read window by window | {accuracy:.3f} |"
            + " |" * (1 + len(BETA_NAMES))
        )


if __name__ == "__main__":
    main()
