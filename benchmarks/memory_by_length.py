"""Memory against clip length: the peak resident memory of an MP4 export and of the physical measures,
each in a fresh process, for clips of several lengths (issue 40: flat in the clip's length).

    python benchmarks/memory_by_length.py --frames 300 1200 2400 --bodies 2

Prints a markdown table: frames, bodies, what ran, the peak RSS over the process's baseline (the model
files and libraries loaded), and the seconds it took.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

CHILD = """
import json, resource, sys, tempfile, time
import numpy as np
from odoriko_core.body import BodyModel, Shape
from odoriko_core.motion.physical import physical_measures
from odoriko_core.export import export_clips
from odoriko_core.motion import MotionClip

frames, count, task = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
rng = np.random.default_rng(0)
clips = [
    MotionClip(
        global_orient=rng.normal(size=(frames, 3)) * 0.1,
        body_pose=rng.normal(size=(frames, 21, 3)) * 0.2,
        transl=np.tile([0.0, 0.0, 0.9], (frames, 1)),
        shape=Shape(("female", "male")[index % 2]),
    )
    for index in range(count)
]
bodies = [BodyModel.load(clip.shape.gender) for clip in clips]
physical_measures(clips[0].slice(0, 8), bodies[0])  # every lazy part loaded before the baseline
baseline = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
started = time.perf_counter()
if task == "mp4":
    with tempfile.TemporaryDirectory() as folder:
        export_clips(clips, format="mp4", path=f"{folder}/clip.mp4", body_models=bodies, size=(64, 48))
else:
    for clip, body in zip(clips, bodies):
        physical_measures(clip, body)
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"mb": (peak - baseline) / 1024, "s": time.perf_counter() - started}))
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, nargs="+", default=[300, 1200, 2400])
    parser.add_argument("--bodies", type=int, default=2)
    args = parser.parse_args()
    print("| frames | bodies | task | peak memory over baseline (MB) | seconds |\n|---:|---:|---|---:|---:|")
    for task in ("physical measures", "mp4"):
        for frames in args.frames:
            command = [sys.executable, "-c", CHILD, str(frames), str(args.bodies), task.split()[0]]
            found = json.loads(subprocess.run(command, check=True, capture_output=True, text=True).stdout)
            print(f"| {frames} | {args.bodies} | {task} | {found['mb']:.0f} | {found['s']:.1f} |", flush=True)


if __name__ == "__main__":
    main()
