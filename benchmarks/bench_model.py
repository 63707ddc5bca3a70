"""Latency of one guided sample: SAMT `demo`, the previous one-token-per-frame demo, and `paper`,
fp32 and bf16 autocast, batch 1 and 4, with each cell's ratio to the previous demo and to the target.

One sample = 25 UniPC steps over 196 frames with classifier-free guidance (w = 2.5), the conditional
and unconditional passes batched into one forward per step, with a known body, conditioned on a prompt
of ``--text-tokens`` tokens: 16 by default (the corpus's captions are 8–20 MiniLM tokens with the
special tokens), ``max_text_tokens`` (40, the longest the text encoder hands over) for the worst case.
Weights are random: latency does not depend on them. This is the model alone (`sample`), not the
pipeline's encode/decode/grounding. ``--guidance-min-timestep 25`` guides only the steps at t ≥ 25, the
conditional pass alone below (`GuidedDenoiser`). Run with ``OMP_WAIT_POLICY=PASSIVE`` so idle OpenMP threads do
not spin.

A cell whose single guided step, times the step count, would exceed ``--max-sample-s`` is not run in
full: it reports steps × the measured step time, marked "est". (bf16 on CPUs without native bf16,
e.g. AVX2-only, is several times slower than fp32 and would take tens of minutes for `paper`.)

    OMP_WAIT_POLICY=PASSIVE python benchmarks/bench_model.py
"""

from __future__ import annotations

import argparse
import contextlib
import os
import statistics
import time

import torch

from odoriko_core.diffusion import GuidedDenoiser, sample
from odoriko_core.diffusion.guidance import GENERATION_GUIDANCE_MIN_TIMESTEP
from odoriko_core.diffusion.schedule import NUM_TRAIN_TIMESTEPS
from odoriko_core.model import ConditionBatch, Gender, SAMTConfig, ShapeAwareMotionTransformer, ShapeBatch

PRESETS = {
    "demo": SAMTConfig.demo,
    "demo-k1": lambda: SAMTConfig(
        latent_dim=128, ff_dim=256, num_heads=4, num_multimodal_blocks=3, num_refinement_blocks=3
    ),
    "paper": SAMTConfig.paper,
}
"""demo-k1 is the demo generator before patch tokens (latent 128, 3 + 3 blocks, one token per frame)."""
TARGET_S = {1: 0.5, 4: 1.0}
"""The generator issue's targets for one and four bodies, fp32."""


def _guided(
    model: ShapeAwareMotionTransformer, *, batch: int, frames: int, tokens: int, min_timestep: int
) -> GuidedDenoiser:
    config = model.config
    conditions = ConditionBatch.create(
        text_tokens=torch.randn(batch, tokens, config.text_token_dim),
        text_mask=torch.ones(batch, tokens, dtype=torch.bool),
        text_global=torch.randn(batch, config.text_global_dim),
    )
    gender = torch.full((batch,), int(Gender.FEMALE))
    shape = ShapeBatch.condition(gender, torch.randn(batch, config.num_betas))
    frame_mask = torch.ones(batch, frames, dtype=torch.bool)
    return GuidedDenoiser(model, conditions=conditions, shape=shape, frame_mask=frame_mask, min_timestep=min_timestep)


def _cell(
    model: ShapeAwareMotionTransformer,
    *,
    batch: int,
    frames: int,
    steps: int,
    bf16: bool,
    repeats: int,
    budget_s: float,
    max_sample_s: float,
    tokens: int,
    min_timestep: int,
) -> tuple[float, str]:
    """(seconds, 'runs' or 'est'): the median over full samples, or steps × one timed guided step."""
    denoiser = _guided(model, batch=batch, frames=frames, tokens=tokens, min_timestep=min_timestep)
    shape = (batch, frames, model.config.motion_dim)
    autocast = torch.autocast("cpu", dtype=torch.bfloat16) if bf16 else contextlib.nullcontext()
    x_t, timesteps = torch.zeros(shape), torch.full((batch,), NUM_TRAIN_TIMESTEPS - 1)
    times: list[float] = []
    with torch.inference_mode(), autocast:
        denoiser(x_t, timesteps)  # warms up the allocator and oneDNN's kernels for these shapes
        start = time.perf_counter()
        denoiser(x_t, timesteps)
        step_s = time.perf_counter() - start
        if step_s * steps > max_sample_s:
            return step_s * steps, "est"
        while len(times) < repeats and sum(times) < budget_s:
            start = time.perf_counter()
            sample(denoiser, shape, steps=steps, generator=torch.Generator().manual_seed(len(times)))
            times.append(time.perf_counter() - start)
    return statistics.median(times), str(len(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--configs", nargs="+", default=list(PRESETS), choices=list(PRESETS))
    parser.add_argument("--text-tokens", type=int, default=16, help="prompt length in tokens (worst case: 40)")
    parser.add_argument("--batches", nargs="+", type=int, default=[1, 4])
    parser.add_argument("--frames", type=int, default=196)
    parser.add_argument("--steps", type=int, default=25)
    parser.add_argument(
        "--guidance-min-timestep",
        type=int,
        default=GENERATION_GUIDANCE_MIN_TIMESTEP,
        help="guide only at t ≥ this (default: the pipeline's; 0 guides every step, the paper's sampler)",
    )
    parser.add_argument("--repeats", type=int, default=5, help="most timed samples per cell")
    parser.add_argument("--budget-s", type=float, default=30.0, help="no new sample once a cell has used this")
    parser.add_argument("--max-sample-s", type=float, default=300.0, help="estimate cells slower than this")
    parser.add_argument(
        "--threads",
        type=int,
        default=len(os.sched_getaffinity(0)),
        help="default: the cores this process may use",
    )
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    print(
        f"threads={torch.get_num_threads()} OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY', 'unset')} "
        f"torch={torch.__version__} frames={args.frames} steps={args.steps} text tokens={args.text_tokens} "
        f"(UniPC, CFG batched, guided at t ≥ {args.guidance_min_timestep})"
    )
    print(
        "| config | params | batch | fp32 median (s) | runs | × demo-k1 | × target | bf16 autocast median (s) | runs |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    baseline: dict[int, float] = {}
    for name in sorted(args.configs, key=lambda n: n != "demo-k1"):
        torch.manual_seed(0)
        model = ShapeAwareMotionTransformer(PRESETS[name]()).eval()
        params = sum(p.numel() for p in model.parameters())
        for batch in args.batches:
            (fp32, fp32_runs), (bf16, bf16_runs) = (
                _cell(
                    model,
                    batch=batch,
                    frames=args.frames,
                    steps=args.steps,
                    bf16=bf16,
                    repeats=args.repeats,
                    budget_s=args.budget_s,
                    max_sample_s=args.max_sample_s,
                    tokens=min(args.text_tokens, model.config.max_text_tokens),
                    min_timestep=args.guidance_min_timestep,
                )
                for bf16 in (False, True)
            )
            if name == "demo-k1":
                baseline[batch] = fp32
            versus = f"{fp32 / baseline[batch]:.2f}" if batch in baseline else ""
            target = f"{fp32 / TARGET_S[batch]:.2f}" if batch in TARGET_S and args.steps == 25 else ""
            print(
                f"| {name} | {params / 1e6:.2f}M | {batch} | {fp32:.3f} | {fp32_runs} | {versus} | {target} "
                f"| {bf16:.3f} | {bf16_runs} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
