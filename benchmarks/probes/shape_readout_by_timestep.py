"""Where the estimator's shape heads get their information: gender accuracy and β error of one head
readout at each timestep t, from pure-noise motion and the keypoints of held-out corpus clips.

At t = T − 1 the motion input is noise, so whatever the heads know there comes from the keypoints. A
model whose heads were trained at every t (the paper's recipe) can score well in training by reading
the shape off the noised true motion at small t, and then shows no skill at t = T − 1; that is what this
script measured on the 3,200-step demo run (docs/training-notebook.md). For scale, it also scores one of the
estimator's proportion features alone: the clip's 2D hip / shoulder width ratio, split at its median.

    python benchmarks/probes/shape_readout_by_timestep.py --checkpoint runs/demo/checkpoint --clips 48
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from odoriko_core.evaluation.demo_protocol import ProtocolConfig, heldout_samples
from odoriko_core.model.inputs import ConditionBatch, ShapeBatch
from odoriko_core.model.proportions import keypoint_proportions
from odoriko_core.pipeline import Odoriko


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
    tokens = [model.keypoint_encoder.encode_array(s.keypoints_2d).tokens for s in samples]
    ratios = np.array(
        [float(keypoint_proportions(t[None], torch.ones(1, t.shape[0], dtype=torch.bool))[0, -1]) for t in tokens]
    )
    by_ratio = np.mean((ratios < np.median(ratios)) == truth_male)
    print(f"| (hip / shoulder width ratio < its median ⇒ male) | {by_ratio:.3f} | |")
    with torch.no_grad():
        for t in args.timesteps:
            male, betas = [], []
            for clip_tokens in tokens:
                probabilities, estimates = [], []
                for start in range(0, max(clip_tokens.shape[0] - window, 0) + 1, window // 2):
                    keypoints = clip_tokens[None, start : start + window]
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
