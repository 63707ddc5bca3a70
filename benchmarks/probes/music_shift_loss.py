"""How much the generator's denoising depends on the music being in time: the x0 error on held-out corpus
dances when the music is shifted against the motion by k frames.

A generator that follows the music denoises best with the music where it was (k = 0), and clearly worse
half a beat away (k ≈ ±4 at the corpus's ~9-frame beat). One that ignores the music scores the same at
every k. Each dance is noised once at every timestep 0…49 with fixed noise; the table gives the mean
squared x0 error over t ≥ 40 (where the motion is still open) and over all t, relative to k = 0.

    python benchmarks/probes/music_shift_loss.py --dances 16
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from odoriko_core.diffusion.schedule import CosineSchedule
from odoriko_core.evaluation.demo_protocol import ProtocolConfig, collect
from odoriko_core.model.inputs import ConditionBatch, Gender, ShapeBatch
from odoriko_core.motion.representation import encode
from odoriko_core.pipeline import Odoriko

SHIFTS = range(-6, 7)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", default=None, help="default: the shipped demo checkpoint")
    parser.add_argument("--dances", type=int, default=16)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    model = Odoriko.from_pretrained(args.checkpoint)
    generator, schedule = model.model.generator, CosineSchedule()
    dances = collect(ProtocolConfig(walks=0, jumps=0, dances=args.dances, estimations=0)).dances
    timesteps = torch.arange(schedule.num_train_timesteps)
    late = timesteps >= 40
    errors = np.zeros((len(SHIFTS), 2))
    with torch.no_grad():
        for sample in dances:
            features, _ = encode(sample.clip, model.body(sample.clip.shape.gender))
            x0 = model.checkpoint.generation_stats.normalize(features.float())[None]
            frames, batch = x0.shape[1], len(timesteps)
            noise = torch.randn((batch, *x0.shape[1:]), generator=torch.Generator().manual_seed(sample.index))
            x_t = schedule.q_sample(x0.expand(batch, -1, -1), timesteps, noise=noise)
            music = model.checkpoint.music_stats.normalize(
                model.encode_music(sample.music_path, offset_s=sample.music_offset_s).tokens
            )
            gender = Gender.MALE if sample.clip.shape.gender == "male" else Gender.FEMALE
            shape = ShapeBatch.condition(
                torch.full((batch,), int(gender)),
                torch.tensor(sample.clip.shape.betas, dtype=torch.float32).expand(batch, -1),
            )
            for row, shift in enumerate(SHIFTS):
                # Motion frame f hears music frame f + shift (clamped at the ends of the crop).
                index = torch.clamp(torch.arange(frames) + shift, 0, music.shape[0] - 1)
                conditions = ConditionBatch.create(music=music[index][None].expand(batch, -1, -1))
                out = generator(
                    x_t, timesteps, conditions=conditions, shape=shape, frame_mask=torch.ones(batch, frames, dtype=bool)
                )
                error = ((out.x0 - x0) ** 2).mean(dim=(1, 2))
                errors[row] += [float(error[late].mean()), float(error.mean())]
    errors /= len(dances)
    reference = errors[list(SHIFTS).index(0)]
    print(f"{len(dances)} held-out dances; x0 error with the music shifted by k frames, relative to k = 0")
    print("| k (frames) | " + " | ".join(str(k) for k in SHIFTS) + " |")
    print("|---|" + "---:|" * len(SHIFTS))
    for column, name in enumerate(("t ≥ 40", "all t")):
        print(f"| {name} | " + " | ".join(f"{e / reference[column]:.3f}" for e in errors[:, column]) + " |")
    print(f"(k = 0: {reference[0]:.4f} at t ≥ 40, {reference[1]:.4f} over all t)")


if __name__ == "__main__":
    main()
