"""Where a guided denoising step of the shipped generator spends its time, and what dynamic int8
quantisation of the blocks' linear layers would give: its speed, and how far its sample moves from the
fp32 one drawn from the same noise (a fast sample of a different motion is no lever). With `--compile`,
also `torch.compile` (inductor, static shapes) against eager, one body, in the same process.

One sample = 25 UniPC steps over `--frames` frames, classifier-free guidance batched into one forward,
a random `--text-tokens`-token condition, as `benchmarks/bench_model.py` builds it.

    OMP_WAIT_POLICY=PASSIVE python -m benchmarks.probes.denoiser_levers
"""

from __future__ import annotations

import argparse
import copy
import statistics
import time

import torch
from torch import nn

from benchmarks.bench_model import _guided
from odoriko_core.checkpoint import DEMO_CHECKPOINT, load_checkpoint
from odoriko_core.diffusion import GuidedDenoiser, sample
from odoriko_core.model import ShapeAwareMotionTransformer
from odoriko_core.model.odoriko import OdorikoModel


def _seconds(denoiser: GuidedDenoiser, shape: tuple[int, int, int], *, repeats: int) -> tuple[float, float]:
    """(one guided step, one 25-step sample), medians after a warm-up."""
    x_t, timesteps = torch.zeros(shape), torch.zeros(shape[0], dtype=torch.long)
    with torch.inference_mode():
        denoiser(x_t, timesteps)
        steps = []
        for _ in range(10):
            start = time.perf_counter()
            denoiser(x_t, timesteps)
            steps.append(time.perf_counter() - start)
        samples = []
        for seed in range(repeats):
            start = time.perf_counter()
            sample(denoiser, shape, steps=25, generator=torch.Generator().manual_seed(seed))
            samples.append(time.perf_counter() - start)
    return statistics.median(steps), statistics.median(samples)


def _int8_blocks(model: ShapeAwareMotionTransformer) -> ShapeAwareMotionTransformer:
    """The transformer blocks' linear layers as dynamic int8; embeddings and heads stay fp32."""
    quantised = copy.deepcopy(model)
    for name in ("multimodal_blocks", "refinement_blocks"):
        blocks = getattr(quantised, name)
        setattr(quantised, name, torch.ao.quantization.quantize_dynamic(blocks, {nn.Linear}, dtype=torch.qint8))
    return quantised


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=196)
    parser.add_argument("--text-tokens", type=int, default=16)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--compile", action="store_true", help="also time torch.compile against eager")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    checkpoint = load_checkpoint(DEMO_CHECKPOINT)
    full = OdorikoModel(checkpoint.config)
    full.load_state_dict(checkpoint.state_dict)
    model = full.generator.eval()
    motion_dim = model.config.motion_dim

    denoiser = _guided(model, batch=1, frames=args.frames, tokens=args.text_tokens)
    x_t, timesteps = torch.zeros(1, args.frames, motion_dim), torch.zeros(1, dtype=torch.long)
    with torch.inference_mode(), torch.profiler.profile(activities=[torch.profiler.ProfilerActivity.CPU]) as prof:
        for _ in range(10):
            denoiser(x_t, timesteps)
    events = sorted(prof.key_averages(), key=lambda event: -event.self_cpu_time_total)
    total = sum(event.self_cpu_time_total for event in events)
    print(f"one guided step, one body: {total / 10 / 1e3:.1f} ms (profiled); share of the step by operator")
    print("| operator | calls per step | share |\n|---|---:|---:|")
    for event in events[:8]:
        print(f"| {event.key} | {event.count // 10} | {event.self_cpu_time_total / total:.0%} |")

    print("\n| weights | bodies | step (ms) | 25-step sample (s) |\n|---|---:|---:|---:|")
    quantised = _int8_blocks(model)
    for name, network in (("fp32", model), ("int8 dynamic (blocks)", quantised)):
        for bodies in (1, 4):
            guided = _guided(network, batch=bodies, frames=args.frames, tokens=args.text_tokens)
            step_s, sample_s = _seconds(guided, (bodies, args.frames, motion_dim), repeats=args.repeats)
            print(f"| {name} | {bodies} | {step_s * 1e3:.1f} | {sample_s:.3f} |", flush=True)

    if args.compile:
        guided = _guided(model, batch=1, frames=args.frames, tokens=args.text_tokens)
        shape = (1, args.frames, motion_dim)
        _, eager_s = _seconds(guided, shape, repeats=args.repeats)
        start = time.perf_counter()
        guided.model = torch.compile(model, dynamic=False)
        with torch.inference_mode():
            guided(torch.zeros(shape), torch.zeros(1, dtype=torch.long))
        compile_s = time.perf_counter() - start
        _, compiled_s = _seconds(guided, shape, repeats=args.repeats)
        print(
            f"\ntorch.compile, one body: eager {eager_s:.3f} s, compiled {compiled_s:.3f} s a sample "
            f"(compiling took {compile_s:.1f} s, again for every new batch, length or prompt length)"
        )

    guided = _guided(model, batch=1, frames=args.frames, tokens=args.text_tokens)
    shape = (1, args.frames, motion_dim)
    with torch.inference_mode():
        reference = sample(guided, shape, steps=25, generator=torch.Generator().manual_seed(0)).x0
        other_noise = sample(guided, shape, steps=25, generator=torch.Generator().manual_seed(1)).x0
        guided.model = quantised  # the same condition, shape and noise through the int8 network
        candidate = sample(guided, shape, steps=25, generator=torch.Generator().manual_seed(0)).x0

    def rms(x: torch.Tensor) -> float:
        return float(x.pow(2).mean().sqrt())

    print(
        f"\nRMS over the sample's normalised features: fp32 sample {rms(reference):.2f}; int8 against fp32, "
        f"same noise {rms(candidate - reference):.2f}; fp32 from other noise against fp32 "
        f"{rms(other_noise - reference):.2f} (how far apart two different motions are)"
    )


if __name__ == "__main__":
    main()
