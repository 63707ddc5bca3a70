"""Time of each export format for one body and for a three-body comparison, and the size of the file.

The clips are generated once by the demo checkpoint (a 196-frame walk, 10 s at 20 fps); each format is
then exported in memory (`export_to_bytes`, what the studio's download buttons call) `--repeats` times.
MP4 is rendered at the default 640×480.

    python benchmarks/bench_export.py --repeats 3
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import torch

from benchmarks.cpu_steal import StealMeter
from odoriko_core.body import Shape
from odoriko_core.export import FORMATS, export_to_bytes
from odoriko_core.pipeline import Odoriko


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--frames", type=int, default=196)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--formats", nargs="+", choices=FORMATS, default=list(FORMATS))
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    model = Odoriko.from_pretrained()
    shapes = [Shape("female").with_beta(0, -1.5), Shape("male"), Shape("male").with_beta(0, 2.0)]
    clips = model.generate(text="a person walks forward", shapes=shapes, num_frames=args.frames, seed=0)
    print(
        f"threads={args.threads} OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY', 'unset')} "
        f"frames={args.frames} repeats={args.repeats}"
    )
    print("| format | bodies | median (s) | min (s) | file size (kB) |")
    print("|---|---:|---:|---:|---:|")
    steal = StealMeter()
    for format in args.formats:
        for bodies in (clips[1:2], clips):
            seconds, size = [], 0
            labels = [f"{i + 1} · {clip.shape.summary()}" for i, clip in enumerate(bodies)]  # as the studio's MP4
            for _ in range(args.repeats):
                started = time.perf_counter()
                exported = export_to_bytes(bodies, format=format, labels=labels)
                seconds.append(time.perf_counter() - started)
                size = len(exported.data)
            print(
                f"| {format} | {len(bodies)} | {statistics.median(seconds):.2f} | {min(seconds):.2f} | "
                f"{size / 1000:.0f} |",
                flush=True,
            )
    print(f"\nthe clip lasts {args.frames / 20:.1f} s; CPU time taken by the hypervisor (steal): {steal.share():.0%}")


if __name__ == "__main__":
    main()
