"""Where the estimator's shape heads get their information: gender accuracy and β error of one head
readout at each timestep t, from pure-noise motion and the keypoints of held-out corpus clips.

At t = T − 1 the motion input is noise, so whatever the heads know there comes from the keypoints. A
model whose heads were trained at every t (the paper's recipe) can score well in training by reading
the shape off the noised true motion at small t, and then shows no skill at t = T − 1; that is what this
script measured on the 3,200-step demo run (docs/training.md). For scale, it also scores one hand-made
keypoint feature: the median 2D hip-width / shoulder-width ratio, split at its median over the clips.

    python benchmarks/shape_readout_by_timestep.py --checkpoint runs/demo/checkpoint --clips 48
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from odoriko_core.evaluation.demo_protocol import ProtocolConfig, heldout_samples
from odoriko_core.model.inputs import ConditionBatch, ShapeBatch
from odoriko_core.pipeline import Odoriko
from odoriko_core.skeleton import OPENPOSE18_NAMES

_JOINT = {name: index for index, name in enumerate(OPENPOSE18_NAMES)}


def hip_shoulder_ratio(keypoints: np.ndarray, *, min_confidence: float = 0.1) -> float:
    """Median over frames (T, 18, 3) where both hips and shoulders are seen of 2D hip / shoulder width."""
    def width(left: str, right: str) -> np.ndarray:
        return np.linalg.norm(keypoints[:, _JOINT[left], :2] - keypoints[:, _JOINT[right], :2], axis=-1)

    joints = [_JOINT[name] for name in ("left_hip", "right_hip", "left_shoulder", "right_shoulder")]
    seen = (keypoints[:, joints, 2] > min_confidence).all(axis=1)
    shoulders, hips = width("left_shoulder", "right_shoulder")[seen], width("left_hip", "right_hip")[seen]
    wide = shoulders > 5.0  # pixels: a side view leaves no width to divide by
    return float(np.median(hips[wide] / shoulders[wide])) if wide.any() else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", default=None, help="default: the shipped demo checkpoint")
    parser.add_argument("--clips", type=int, default=48)
    parser.add_argument("--timesteps", type=int, nargs="+", default=[49, 40, 30, 20, 10, 2])
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    model = Odoriko.from_pretrained(args.checkpoint)
    estimator, window = model.model.estimator, model.estimation_window
    samples = [sample for _, sample in zip(range(args.clips), heldout_samples(ProtocolConfig()), strict=False)]
    truth_male = np.array([s.clip.shape.gender == "male" for s in samples])
    truth_betas = np.stack([s.clip.shape.betas_array() for s in samples])
    noise = torch.Generator().manual_seed(0)
    print(f"{len(samples)} held-out clips, {window}-frame windows (half overlapping); {truth_male.mean():.2f} male")
    print("| t | gender accuracy | β MAE |")
    print("|---:|---:|---:|")
    majority = max(truth_male.mean(), 1 - truth_male.mean())
    print(f"| (majority gender / β = 0) | {majority:.3f} | {np.abs(truth_betas).mean():.3f} |")
    ratios = np.array([hip_shoulder_ratio(s.keypoints_2d) for s in samples])
    valid = np.isfinite(ratios)
    by_ratio = np.mean((ratios[valid] < np.median(ratios[valid])) == truth_male[valid])
    print(f"| (hip / shoulder width ratio < its median ⇒ male, {valid.sum()} clips) | {by_ratio:.3f} | |")
    with torch.no_grad():
        for t in args.timesteps:
            male, betas = [], []
            for sample in samples:
                tokens = model.keypoint_encoder.encode_array(sample.keypoints_2d).tokens
                probabilities, estimates = [], []
                for start in range(0, max(tokens.shape[0] - window, 0) + 1, window // 2):
                    keypoints = tokens[None, start : start + window]
                    frames = keypoints.shape[1]
                    out = estimator(
                        torch.randn(1, frames, estimator.config.motion_dim, generator=noise),
                        torch.tensor([t]),
                        conditions=ConditionBatch.create(keypoints=keypoints),
                        shape=ShapeBatch.estimate(1),
                        frame_mask=torch.ones(1, frames, dtype=torch.bool),
                    )
                    probabilities.append(float(out.gender_logits.softmax(-1)[0, 1]))
                    estimates.append(out.betas[0].numpy())
                male.append(np.mean(probabilities) >= 0.5)
                betas.append(np.mean(estimates, axis=0))
            accuracy = np.mean(np.array(male) == truth_male)
            print(f"| {t} | {accuracy:.3f} | {np.abs(np.stack(betas) - truth_betas).mean():.3f} |", flush=True)


if __name__ == "__main__":
    main()
