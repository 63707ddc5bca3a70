"""The physical table: how generated motion meets the floor, raw and cleaned, beside the corpus.

For each family, two bodies of different shape (a short woman, a tall heavy man) perform it in the
corpus (its generators, one random stream) and in the model (one prompt, locked noise, several seeds),
once with `raw=True` and once with the default cleanup. Prints the medians over clips of the
`evaluation.physical` measures, then the seam pop of long walks and the cleanup's cost.

    python benchmarks/physical_table.py --seeds 3
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from odoriko_core.body import BodyModel, Shape
from odoriko_core.data.corpus.dance import dance
from odoriko_core.data.corpus.generate import FAMILIES
from odoriko_core.data.corpus.music import track
from odoriko_core.data.corpus.solve import solve
from odoriko_core.data.corpus.subject import make_subject
from odoriko_core.evaluation.physical import PhysicalMeasures, physical_measures
from odoriko_core.motion import MOTION_FPS, MotionClip
from odoriko_core.motion.cleanup import clean_contacts
from odoriko_core.pipeline import Odoriko, window_seams

BODIES = (Shape("female", betas=(-1.5,) + (0.0,) * 9), Shape("male", betas=(2.0, 1.0) + (0.0,) * 8))
PROMPTS = {
    "walk": "a person walks forward",
    "jog": "a person jogs forward",
    "run": "a person runs forward",
    "jump_in_place": "a person jumps in place",
    "jump_forward": "a person jumps forward twice",
    "sit_stand": "a person sits down on a chair and stands up",
    "dance": None,
}
SONG = "happy_acoustic_1"
FRAMES = 160
COLUMNS = ("float", "hover", "skate", "lowest", "peak", "jitter")


def corpus_clip(family: str, shape: Shape, seed: int) -> MotionClip:
    subject = make_subject(shape)
    rng = np.random.default_rng([seed, 17])
    if family == "dance":
        music = track(SONG)
        beats = music.dance_beats()[music.dance_beats() < FRAMES]
        period = float(np.median(np.diff(music.dance_beats())))
        segment = dance(rng, subject, frames=FRAMES, fps=MOTION_FPS, beats=beats, bpm=60 * MOTION_FPS / period)
    else:
        segment = FAMILIES[family].generate(rng, subject, frames=FRAMES, fps=MOTION_FPS)
    solved = solve(segment, subject.rig, fps=MOTION_FPS)
    return MotionClip(solved.global_orient, solved.body_pose, solved.transl, shape)


def summary(rows: list[PhysicalMeasures]) -> str:
    def median(name: str, scale: float = 1.0) -> float:
        return float(np.nanmedian([getattr(r, name) for r in rows])) * scale

    return (
        f"{median('float_cm'):6.2f} {median('hover', 100):6.0f} {median('skate', 100):6.0f} "
        f"{min(r.penetration_cm for r in rows):7.2f} {median('peak_joint_speed_ms'):6.2f} {median('jitter_cm'):6.3f}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", default=None)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    model = Odoriko.from_pretrained(args.checkpoint)
    bodies = {shape.gender: BodyModel.load(shape.gender) for shape in BODIES}
    song = f"assets/audio/{SONG}.ogg"
    print("float: median lower-foot height (cm) when a foot bears weight; hover: % of those frames > 2 cm;")
    print("skate: % of flat-foot frames sliding > 2.5 cm/frame; lowest vertex (cm); peak joint speed (m/s, p99);")
    print(f"jitter (cm/frame^3). Bodies {BODIES[0]} and {BODIES[1]}; {args.seeds} seeds; {FRAMES} frames.\n")
    columns = " ".join(f"{name:>{7 if name == 'lowest' else 6}s}" for name in COLUMNS)
    print(f"{'family':14s} {'source':10s} {columns}")
    for family, prompt in PROMPTS.items():
        rows: dict[str, list[PhysicalMeasures]] = {"corpus": [], "raw": [], "cleaned": []}
        for seed in range(args.seeds):
            for shape in BODIES:
                rows["corpus"].append(physical_measures(corpus_clip(family, shape, seed), bodies[shape.gender]))
            for raw in (True, False):
                condition = {"text": prompt} if prompt else {"music": song}
                clips = model.generate(**condition, shapes=list(BODIES), num_frames=FRAMES, seed=seed, raw=raw)
                for clip, shape in zip(clips, BODIES, strict=True):
                    rows["raw" if raw else "cleaned"].append(physical_measures(clip, bodies[shape.gender]))
        for source, measured in rows.items():
            print(f"{family:14s} {source:10s} {summary(measured)}")

    frames = 280
    seconds = frames / MOTION_FPS
    print(f"\nseam pop of {seconds:.0f} s walks (acceleration at the seam / the clip's median), per seed and body:")
    for raw in (True, False):
        pops = []
        for seed in range(args.seeds):
            clips = model.generate(text=PROMPTS["walk"], shapes=list(BODIES), num_frames=frames, seed=seed, raw=raw)
            for clip, shape in zip(clips, BODIES, strict=True):
                pops.append(physical_measures(clip, bodies[shape.gender], seams=window_seams(frames)).seam_pop)
        print(f"  {'raw' if raw else 'cleaned':8s} " + " ".join(f"{p:.2f}" for p in pops))

    shape = BODIES[1]
    timings_generate, timings_clean = [], []
    for seed in range(5):
        started = time.perf_counter()
        (clip,) = model.generate(text=PROMPTS["walk"], shapes=[shape], num_frames=FRAMES, seed=seed, raw=True)
        timings_generate.append(time.perf_counter() - started)
        started = time.perf_counter()
        clean_contacts(clip, bodies[shape.gender])
        timings_clean.append(time.perf_counter() - started)
    generate_s, clean_s = float(np.median(timings_generate)), float(np.median(timings_clean))
    share = 100 * clean_s / generate_s
    print(f"\none body, {FRAMES} frames: raw generate {generate_s:.3f} s, cleanup {clean_s:.3f} s ({share:.0f} %)")


if __name__ == "__main__":
    main()
