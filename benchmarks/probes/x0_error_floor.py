"""Can the generator give back a motion it is shown almost clean? Its x0 error at low noise levels
against returning the noisy input as it is, on held-out corpus clips.

At t = 0 and 1 the input is the clean motion plus noise of variance (1 − ᾱ_t)/ᾱ_t (0.0018 and 0.0055 in
the normalised features), so an x0 error above that means the network loses part of what it is given:
a floor set by the network, not by the noise. The sampler's last step hands that error to the user.
"Frame to frame" is the part of the error that changes between consecutive frames (half the mean
squared difference of the error between frames), which is what makes a motion jitter and puts speed
minima where the corpus has none. Fixed noise per clip, each clip with its own condition (music for
dances, the first caption otherwise).

    python benchmarks/probes/x0_error_floor.py --clips 24
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from odoriko_core.diffusion.schedule import CosineSchedule
from odoriko_core.evaluation.demo_protocol import ProtocolConfig, heldout_samples
from odoriko_core.model.inputs import ShapeBatch
from odoriko_core.motion.representation import encode
from odoriko_core.pipeline import Odoriko

TIMESTEPS = (0, 1, 2, 5, 10, 20)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", default=None, help="default: the shipped demo checkpoint")
    parser.add_argument("--clips", type=int, default=24, help="held-out clips of each task (dances, text)")
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    model = Odoriko.from_pretrained(args.checkpoint)
    generator, schedule = model.model.generator, CosineSchedule()
    clips = {"m2d": [], "t2m": []}
    for sample in heldout_samples(ProtocolConfig()):
        if len(clips[sample.task]) < args.clips:
            clips[sample.task].append(sample)
        if all(len(found) == args.clips for found in clips.values()):
            break
    timesteps = torch.tensor(TIMESTEPS)
    abar = schedule.alphas_cumprod[timesteps]
    batch = len(TIMESTEPS)
    rows = {task: np.zeros((3, batch)) for task in clips}
    with torch.no_grad():
        for task, samples in clips.items():
            for sample in samples:
                features, _ = encode(sample.clip, model.body(sample.clip.shape.gender))
                x0 = model.checkpoint.generation_stats.normalize(features.float())[None]
                noise = torch.randn((batch, *x0.shape[1:]), generator=torch.Generator().manual_seed(sample.index))
                x_t = schedule.q_sample(x0.expand(batch, -1, -1), timesteps, noise=noise)
                if task == "m2d":
                    music = model.encode_music(sample.music_path, offset_s=sample.music_offset_s).tokens[: x0.shape[1]]
                    conditions = model.condition_batch(text=None, music=music, batch=batch)
                else:
                    text = model.text_encoder.encode(sample.captions[0])
                    conditions = model.condition_batch(text=text, music=None, batch=batch)
                shape = ShapeBatch.from_shapes([sample.clip.shape] * batch)
                frame_mask = torch.ones(batch, x0.shape[1], dtype=torch.bool)
                out = generator(x_t, timesteps, conditions=conditions, shape=shape, frame_mask=frame_mask)
                error = out.x0 - x0
                identity = x_t / abar.sqrt()[:, None, None] - x0
                rows[task] += [
                    (error**2).mean(dim=(1, 2)).numpy(),
                    (identity**2).mean(dim=(1, 2)).numpy(),
                    (torch.diff(error, dim=1) ** 2).mean(dim=(1, 2)).numpy() / 2,
                ]
            rows[task] /= len(samples)
    print(f"{args.clips} held-out dances and {args.clips} text clips; mean squared x0 error, normalised features")
    print("| clips | t | " + " | ".join(str(t) for t in TIMESTEPS) + " |")
    print("|---|---|" + "---:|" * batch)
    for task, (model_error, identity_error, frame_to_frame) in rows.items():
        name = "dances" if task == "m2d" else "text"
        print(f"| {name} | generator | " + " | ".join(f"{e:.4f}" for e in model_error) + " |")
        print(f"| {name} | the noisy input | " + " | ".join(f"{e:.4f}" for e in identity_error) + " |")
        print(f"| {name} | generator, frame to frame | " + " | ".join(f"{e:.4f}" for e in frame_to_frame) + " |")


if __name__ == "__main__":
    main()
