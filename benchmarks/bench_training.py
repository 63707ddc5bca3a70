"""Training throughput (steps/s, samples/s) of the `demo` and `paper` configs on this machine.

    OMP_WAIT_POLICY=PASSIVE python benchmarks/bench_training.py [--configs demo paper] [--steps 5]

Synthetic data with the corpus's shapes: text-to-motion clips of 120 frames (the corpus mean is 127)
with 12-token captions, plus estimation windows of 16–64 frames, at the batch sizes of the demo run.
The first step is a warm-up and is not timed.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import torch

from odoriko_core.model.config import OdorikoConfig
from odoriko_core.motion import MotionStats
from odoriko_core.training import PreparedData, TrainConfig, Trainer
from odoriko_core.training.prepared import PreparedSample

PRESETS = {"demo": OdorikoConfig.demo, "paper": OdorikoConfig.paper}


def synthetic_data(*, clips: int = 64, frames: int = 120) -> PreparedData:
    generator = torch.Generator().manual_seed(0)
    samples = [
        PreparedSample(
            task="t2m",
            motion=torch.randn(frames, 136, generator=generator),
            estimation_motion=torch.randn(frames, 142, generator=generator),
            gender=i % 2,
            betas=torch.randn(10, generator=generator),
            shape_known=True,
            caption_ids=[i % 8],
            music_track=None,
            music_offset=0,
            keypoints=torch.rand(frames, 54, generator=generator),
        )
        for i in range(clips)
    ]
    captions = [
        (torch.randn(12, 384, generator=generator).half(), torch.randn(384, generator=generator)) for _ in range(8)
    ]

    def identity(dim: int) -> MotionStats:
        return MotionStats(mean=torch.zeros(dim), std=torch.ones(dim))

    return PreparedData(
        samples=samples,
        captions=captions,
        music=[],
        generation_stats=identity(136),
        estimation_stats=identity(142),
        music_stats=identity(35),
    )


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--configs", nargs="+", default=list(PRESETS), choices=list(PRESETS))
    parser.add_argument("--steps", type=int, default=5, help="timed steps per config")
    parser.add_argument("--batch-size", type=int, default=24)
    parser.add_argument("--estimation-batch-size", type=int, default=8)
    args = parser.parse_args(argv)
    data = synthetic_data()
    print(
        f"torch {torch.__version__}, {torch.get_num_threads()} threads; batch {args.batch_size} generation "
        f"(120 frames) + {args.estimation_batch_size} estimation (16-64 frames)\n"
    )
    print("| config | parameters | s/step (median) | steps/s | samples/s |\n|---|---:|---:|---:|---:|")
    for name in args.configs:
        config = TrainConfig(
            batch_size=args.batch_size,
            estimation_batch_size=args.estimation_batch_size,
            save_every=10**9,
            log_every=10**9,
        )
        with tempfile.TemporaryDirectory() as folder:
            trainer = Trainer(
                data, model_config=PRESETS[name](), train_config=config, out_dir=Path(folder), body_model_id="benchmark"
            )
            trainer.train_step()
            times = []
            for _ in range(args.steps):
                started = time.perf_counter()
                trainer.train_step()
                times.append(time.perf_counter() - started)
        median = statistics.median(times)
        samples = args.batch_size + args.estimation_batch_size
        print(
            f"| {name} | {trainer.model.num_parameters() / 1e6:.2f}M | {median:.2f} | {1 / median:.3f} | "
            f"{samples / median:.1f} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
