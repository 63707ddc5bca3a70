"""`Odoriko.generate` as the studio calls it: latency against steps and bodies, and where the time goes.

Two tables, both of the shipped checkpoint (or ``--checkpoint``), a 196-frame text condition, guided
UniPC, median of ``--repeats`` calls after one warm-up:

1. latency for steps 1, 5, 10, 25, 50 × bodies 1, 2, 4, 6, with each cell's ratio to one body at the
   same steps (the speed issue's "four bodies ≤ 2× one body") and to its target (1 s for one body at 25
   steps, slider release to motion; 1.5 s for four; 0.4 s for a draft), a row per guidance interval
   given (``--guidance-min-timesteps 0 25``: guided at every step, and at t ≥ 25 only);
2. one call split by stage: text encoding, the denoiser (sampling), decoding the features into SMPL
   parameters, forward kinematics and grounding, and the rest. Stages are timed by wrapping the
   functions `generate` calls, so nothing is changed inside it.

    OMP_WAIT_POLICY=PASSIVE python benchmarks/bench_generate.py
"""

from __future__ import annotations

import argparse
import contextlib
import itertools
import statistics
import time
from collections import defaultdict
from collections.abc import Callable, Iterator

import odoriko_core.pipeline as pipeline
from odoriko_core.body import Shape
from odoriko_core.diffusion.guidance import GENERATION_GUIDANCE_MIN_TIMESTEP
from odoriko_core.pipeline import Odoriko

PROMPT = "a person walks forward and waves with the right hand"
TARGETS_S = {(25, 1): 1.0, (25, 4): 1.5, (5, 1): 0.4}


def _shapes(count: int) -> list[Shape]:
    return [Shape("female" if index % 2 else "male", [0.5 * index] + [0.0] * 9) for index in range(count)]


def _median_seconds(call: Callable[[], object], repeats: int) -> float:
    call()
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        call()
        times.append(time.perf_counter() - started)
    return statistics.median(times)


@contextlib.contextmanager
def _timed(owner: object, name: str, into: dict[str, float], stage: str) -> Iterator[None]:
    original = getattr(owner, name)

    def wrapper(*args: object, **kwargs: object) -> object:
        started = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            into[stage] += time.perf_counter() - started

    setattr(owner, name, wrapper)
    try:
        yield
    finally:
        setattr(owner, name, original)


def stage_split(model: Odoriko, *, bodies: int, steps: int, frames: int, repeats: int) -> dict[str, float]:
    """Median seconds per stage of one call (text encoding is cached after the first call, as in the studio)."""
    runs: list[dict[str, float]] = []
    for _ in range(repeats + 1):
        stages: dict[str, float] = defaultdict(float)
        with contextlib.ExitStack() as stack:
            stack.enter_context(_timed(model.text_encoder, "encode", stages, "text"))
            stack.enter_context(_timed(model, "_generate_windows", stages, "denoiser"))
            stack.enter_context(_timed(pipeline, "decode", stages, "decode"))
            stack.enter_context(_timed(pipeline, "ground", stages, "FK + grounding"))
            started = time.perf_counter()
            model.generate(text=PROMPT, shapes=_shapes(bodies), num_frames=frames, steps=steps)
            stages["total"] = time.perf_counter() - started
        stages["rest"] = stages["total"] - sum(v for k, v in stages.items() if k != "total")
        runs.append(stages)
    return {stage: statistics.median(run[stage] for run in runs[1:]) for stage in runs[0]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--checkpoint", default=None, help="checkpoint folder (default: the shipped demo)")
    parser.add_argument("--frames", type=int, default=196)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--steps", type=int, nargs="+", default=[1, 5, 10, 25, 50])
    parser.add_argument("--bodies", type=int, nargs="+", default=[1, 2, 4, 6])
    parser.add_argument(
        "--guidance-min-timesteps",
        type=int,
        nargs="+",
        default=[GENERATION_GUIDANCE_MIN_TIMESTEP],
        help="guide only at t ≥ each of these, one table each (default: the pipeline's)",
    )
    args = parser.parse_args()
    model = Odoriko.from_pretrained(args.checkpoint)
    print(f"checkpoint: {args.checkpoint or 'shipped demo'}, {args.frames} frames, median of {args.repeats}\n")

    print("| guided at t ≥ | steps | " + " | ".join(f"{n} bod{'y' if n == 1 else 'ies'}" for n in args.bodies) + " |")
    print("|---:|---:|" + "---:|" * len(args.bodies))
    for steps, min_timestep in itertools.product(args.steps, args.guidance_min_timesteps):
        cells, single = [], None
        for bodies in args.bodies:
            seconds = _median_seconds(
                lambda s=steps, b=bodies, t=min_timestep: model.generate(
                    text=PROMPT, shapes=_shapes(b), num_frames=args.frames, steps=s, guidance_min_timestep=t
                ),
                args.repeats,
            )
            single = seconds if single is None else single
            cell = f"{seconds:.3f} s"
            if bodies > 1:
                cell += f" (×{seconds / single:.2f})"
            target = TARGETS_S.get((steps, bodies))
            if target is not None:
                cell += f", {seconds / target:.2f} of {target:g} s"
            cells.append(cell)
        print(f"| {min_timestep} | {steps} | " + " | ".join(cells) + " |")

    print("\n| stage (25 steps) | 1 body | 4 bodies |\n|---|---:|---:|")
    split = {n: stage_split(model, bodies=n, steps=25, frames=args.frames, repeats=args.repeats) for n in (1, 4)}
    for stage in ("text", "denoiser", "decode", "FK + grounding", "rest", "total"):
        cells = [f"{split[n][stage]:.3f} s ({100 * split[n][stage] / split[n]['total']:.0f} %)" for n in (1, 4)]
        print(f"| {stage} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
