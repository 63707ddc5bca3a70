"""Latency of one guided sample: SAMT `demo` and `paper`, fp32 and bf16 autocast, batch 1 and 4.

One sample = 25 UniPC steps over 196 frames with classifier-free guidance (w = 2.5), the conditional
and unconditional passes batched into one forward per step, conditioned on a prompt of
``max_text_tokens`` (40) tokens — the longest the text encoder hands over — with a known body.
Weights are random: latency does not depend on them. Run with ``OMP_WAIT_POLICY=PASSIVE`` so idle
OpenMP threads do not spin.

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
from odoriko_core.model import ConditionBatch, Gender, SAMTConfig, ShapeAwareMotionTransformer, ShapeBatch

PRESETS = {"demo": SAMTConfig.demo, "paper": SAMTConfig.paper}


def _guided(model: ShapeAwareMotionTransformer, *, batch: int, frames: int) -> GuidedDenoiser:
    config = model.config
    tokens = config.max_text_tokens
    conditions = ConditionBatch.create(
        text_tokens=torch.randn(batch, tokens, config.text_token_dim),
        text_mask=torch.ones(batch, tokens, dtype=torch.bool),
        text_global=torch.randn(batch, config.text_global_dim),
    )
    gender = torch.full((batch,), int(Gender.FEMALE))
    shape = ShapeBatch.condition(gender, torch.randn(batch, config.num_betas))
    frame_mask = torch.ones(batch, frames, dtype=torch.bool)
    return GuidedDenoiser(model, conditions=conditions, shape=shape, frame_mask=frame_mask)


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
) -> str:
    """'median | runs' over full samples, or 'estimate | est' from one timed step."""
    denoiser = _guided(model, batch=batch, frames=frames)
    shape = (batch, frames, model.config.motion_dim)
    autocast = torch.autocast("cpu", dtype=torch.bfloat16) if bf16 else contextlib.nullcontext()
    x_t, timesteps = torch.zeros(shape), torch.zeros(batch, dtype=torch.long)
    times: list[float] = []
    with torch.inference_mode(), autocast:
        denoiser(x_t, timesteps)  # warms up the allocator and oneDNN's kernels for these shapes
        start = time.perf_counter()
        denoiser(x_t, timesteps)
        step_s = time.perf_counter() - start
        if step_s * steps > max_sample_s:
            return f"{step_s * steps:.1f} | est"
        while len(times) < repeats and sum(times) < budget_s:
            start = time.perf_counter()
            sample(denoiser, shape, steps=steps, generator=torch.Generator().manual_seed(len(times)))
            times.append(time.perf_counter() - start)
    return f"{statistics.median(times):.3f} | {len(times)}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--configs", nargs="+", default=list(PRESETS), choices=list(PRESETS))
    parser.add_argument("--batches", nargs="+", type=int, default=[1, 4])
    parser.add_argument("--frames", type=int, default=196)
    parser.add_argument("--steps", type=int, default=25)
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
        f"torch={torch.__version__} frames={args.frames} steps={args.steps} "
        "(UniPC, CFG batched, text padded to max_text_tokens)"
    )
    print("| config | params | batch | fp32 median (s) | runs | bf16 autocast median (s) | runs |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name in args.configs:
        torch.manual_seed(0)
        model = ShapeAwareMotionTransformer(PRESETS[name]()).eval()
        params = sum(p.numel() for p in model.parameters())
        for batch in args.batches:
            cells = [
                _cell(
                    model,
                    batch=batch,
                    frames=args.frames,
                    steps=args.steps,
                    bf16=bf16,
                    repeats=args.repeats,
                    budget_s=args.budget_s,
                    max_sample_s=args.max_sample_s,
                )
                for bf16 in (False, True)
            ]
            print(f"| {name} | {params / 1e6:.2f}M | {batch} | {cells[0]} | {cells[1]} |", flush=True)


if __name__ == "__main__":
    main()
