"""Does a seam placed where the earlier window is quietest pop less? 14 s walks of two bodies over seeds:
the second window is pinned to the first up to a seam chosen among the first window's last `--search`
frames (the one whose loudest body reads the lowest seam pop there), against the pipeline's fixed seam
at frame 196. Both read by `motion.physical.seam_pop` (issue 39's bar: 2).

    python benchmarks/probes/seam_placement.py --search 20 --seeds 10
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from odoriko_core.body import Shape
from odoriko_core.diffusion.samplers import sample
from odoriko_core.diffusion.windows import SEAM_BLEND, Inpainted, seam_weights
from odoriko_core.model.inputs import ShapeBatch
from odoriko_core.motion import MAX_WINDOW_FRAMES, MOTION_DIM, clip_joints, decode
from odoriko_core.motion.cleanup import clean_contacts
from odoriko_core.motion.physical import seam_pop
from odoriko_core.motion.smoothing import smooth_features
from odoriko_core.pipeline import GENERATION_SMOOTHING, GuidedDenoiser, Odoriko

BODIES = (Shape("female", betas=(-1.5,) + (0.0,) * 9), Shape("male", betas=(2.0, 1.0) + (0.0,) * 8))
FRAMES = 280
PROMPT = "a person walks forward"


def window(model: Odoriko, noise: torch.Tensor, known: torch.Tensor | None) -> torch.Tensor:
    """One generation window of the prompt (normalised features), pinned to `known` as the pipeline pins."""
    batch, frames, _ = noise.shape
    denoiser = GuidedDenoiser(
        model.model.generator,
        conditions=model.condition_batch(text=model.text_encoder.encode(PROMPT), music=None, batch=batch),
        shape=ShapeBatch.from_shapes(BODIES),
        frame_mask=torch.ones(batch, frames, dtype=torch.bool),
    )
    if known is not None:
        denoiser = Inpainted(denoiser, known, seam_weights(known.shape[1], blend=SEAM_BLEND))
    return sample(denoiser, (batch, frames, MOTION_DIM), steps=25, sampler="unipc", noise=noise).x0


def joints_of(model: Odoriko, features: torch.Tensor) -> list[np.ndarray]:
    """Each body's cleaned joints, as `generate` returns its clips."""
    features = smooth_features(model.checkpoint.generation_stats.denormalize(features), sigma=GENERATION_SMOOTHING)
    found = []
    for row, shape in zip(features, BODIES, strict=True):
        body = model.body(shape.gender)
        clip = clean_contacts(decode(row.double(), shape=shape, body=body, metadata={}), body)
        found.append(clip_joints(clip, body).numpy()[:, :22])
    return found


def walk(model: Odoriko, seed: int, search: int) -> tuple[int, list[float]]:
    """(seam frame, each body's seam pop) of one seed's walk with the seam chosen in the last `search`."""
    noise = torch.randn(1, FRAMES, MOTION_DIM, generator=torch.Generator().manual_seed(seed)).expand(2, -1, -1)
    first = window(model, noise[:, :MAX_WINDOW_FRAMES], None)
    earlier = joints_of(model, first)
    seam = min(
        range(MAX_WINDOW_FRAMES - search, MAX_WINDOW_FRAMES + 1),
        key=lambda frame: max(seam_pop(joints, [frame]) or 0.0 for joints in earlier),
    )
    start = FRAMES - MAX_WINDOW_FRAMES
    second = window(model, noise[:, start:], first[:, start:seam])
    features = torch.cat([first[:, :start], second], dim=1)
    return seam, [seam_pop(joints, [seam]) or 0.0 for joints in joints_of(model, features)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--search", type=int, default=20, help="frames of the first window's end to choose from")
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    model = Odoriko.from_pretrained()
    for search in (0, args.search):
        pops = []
        for seed in range(args.seeds):
            seam, found = walk(model, seed, search)
            pops += found
            print(f"search {search:2d}, seed {seed}: seam at {seam}, pops " + " ".join(f"{p:.2f}" for p in found))
        print(f"search {search:2d}: {sum(p <= 2 for p in pops)} of {len(pops)} within 2x, max {max(pops):.2f}")


if __name__ == "__main__":
    main()
