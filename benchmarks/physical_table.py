"""The physical table: how generated motion meets the floor, raw and cleaned, beside the corpus.

For each family, two bodies of different shape (a short woman, a tall heavy man) perform it in the
corpus (its generators, one random stream) and in the model (one prompt, locked noise, several seeds),
once with `raw=True` and once with the default cleanup. Prints, as markdown, the medians over clips of
the `motion.physical` measures (by the code of `odoriko evaluate`'s physical section), the seam pop
of long walks, the cleanup's cost, and issue 39's targets with the figures that meet them or not.

    python benchmarks/physical_table.py --seeds 10   # docs/results.md, about 4 minutes on one thread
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
from odoriko_core.diffusion.windows import window_seams
from odoriko_core.evaluation.results.physical import (
    FLOAT_LIMIT_CM,
    LEGEND,
    PEAK_RATIO,
    SEAM_FRAMES,
    SEAM_POP_LIMIT,
    SKATE_MARGIN,
    seam_reading,
    summarise,
    summary_table,
    within_seam_limit,
)
from odoriko_core.motion import MOTION_FPS, MotionClip
from odoriko_core.motion.cleanup import clean_contacts
from odoriko_core.motion.physical import PhysicalMeasures, physical_measures
from odoriko_core.pipeline import Odoriko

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
LOCOMOTION = ("walk", "jog", "run")
COST_SHARE = 10.0  # issue 39's target: the cleanup's cost, % of a one-body generate


def corpus_clip(family: str, shape: Shape, seed: int, *, frames: int = FRAMES) -> MotionClip:
    subject = make_subject(shape)
    rng = np.random.default_rng([seed, 17])
    if family == "dance":
        music = track(SONG)
        beats = music.dance_beats()[music.dance_beats() < frames]
        period = float(np.median(np.diff(music.dance_beats())))
        segment = dance(rng, subject, frames=frames, fps=MOTION_FPS, beats=beats, bpm=60 * MOTION_FPS / period)
    else:
        segment = FAMILIES[family].generate(rng, subject, frames=frames, fps=MOTION_FPS)
    solved = solve(segment, subject.rig, fps=MOTION_FPS)
    return MotionClip(solved.global_orient, solved.body_pose, solved.transl, shape)


def family_rows(model: Odoriko, bodies: dict[str, BodyModel], seeds: int) -> dict[str, dict[str, dict[str, float]]]:
    """family -> corpus / raw / cleaned -> the summary of its clips (seeds × bodies)."""
    table = {}
    for family, prompt in PROMPTS.items():
        rows: dict[str, list[PhysicalMeasures]] = {"corpus": [], "raw": [], "cleaned": []}
        for seed in range(seeds):
            for shape in BODIES:
                rows["corpus"].append(physical_measures(corpus_clip(family, shape, seed), bodies[shape.gender]))
            for raw in (True, False):
                condition = {"text": prompt} if prompt else {"music": f"assets/audio/{SONG}.ogg"}
                clips = model.generate(**condition, shapes=list(BODIES), num_frames=FRAMES, seed=seed, raw=raw)
                for clip, shape in zip(clips, BODIES, strict=True):
                    rows["raw" if raw else "cleaned"].append(physical_measures(clip, bodies[shape.gender]))
        table[family] = {source: summarise(measured) for source, measured in rows.items()}
    return table


def seam_rows(model: Odoriko, bodies: dict[str, BodyModel], seeds: int) -> dict[str, list[tuple[float, float]]]:
    """corpus / raw / cleaned -> the seam reading (`seam_reading`: the pop, and the share of frames away
    from the seam reading over the limit) of each 14 s walk (seeds × bodies); the corpus, made in one
    piece, is read at the frame where a generated walk's seam is."""
    seams = window_seams(SEAM_FRAMES)
    found: dict[str, list[tuple[float, float]]] = {"corpus": []}
    for seed in range(seeds):
        for shape in BODIES:
            clip = corpus_clip("walk", shape, seed, frames=SEAM_FRAMES)
            found["corpus"].append(seam_reading(clip, bodies[shape.gender], seams))
    for raw in (True, False):
        readings = found.setdefault("raw" if raw else "cleaned", [])
        for seed in range(seeds):
            walks = model.generate(
                text=PROMPTS["walk"], shapes=list(BODIES), num_frames=SEAM_FRAMES, seed=seed, raw=raw
            )
            for clip, shape in zip(walks, BODIES, strict=True):
                readings.append(seam_reading(clip, bodies[shape.gender], seams))
    return found


def cost(model: Odoriko, bodies: dict[str, BodyModel]) -> tuple[float, float]:
    """Median seconds of a raw one-body generate and of the cleanup of its clip, over five seeds."""
    shape = BODIES[1]
    timings_generate, timings_clean = [], []
    for seed in range(5):
        started = time.perf_counter()
        (clip,) = model.generate(text=PROMPTS["walk"], shapes=[shape], num_frames=FRAMES, seed=seed, raw=True)
        timings_generate.append(time.perf_counter() - started)
        started = time.perf_counter()
        clean_contacts(clip, bodies[shape.gender])
        timings_clean.append(time.perf_counter() - started)
    return float(np.median(timings_generate)), float(np.median(timings_clean))


def targets(
    table: dict[str, dict[str, dict[str, float]]], readings: dict[str, list[tuple[float, float]]], share: float
) -> list[tuple[str, str, str]]:
    """Issue 39's targets: (target, raw, cleaned), each figure followed by whether it is met."""

    def verdict(ok: bool) -> str:
        return "met" if ok else "**not met**"

    def worst(source: str, name: str, sign: float = 1.0) -> tuple[str, float]:
        family = max(table, key=lambda f: sign * table[f][source][name])
        return family, table[family][source][name]

    pops = {source: [pop for pop, _ in found] for source, found in readings.items()}
    rows = []
    for source in ("raw", "cleaned"):
        family, height = worst(source, "float_cm")
        lowest_family, lowest = worst(source, "lowest_cm", sign=-1.0)
        skates = {f: table[f][source]["skate"] - table[f]["corpus"]["skate"] for f in LOCOMOTION}
        ratios = {f: table[f][source]["peak_ms"] / table[f]["corpus"]["peak_ms"] for f in table}
        fastest = max(ratios, key=ratios.get)
        rows.append(
            [
                f"highest {height:.2f} cm ({family}): {verdict(height <= FLOAT_LIMIT_CM)}",
                f"lowest {lowest:.2f} cm ({lowest_family}): {verdict(lowest >= -FLOAT_LIMIT_CM)}",
                " / ".join(f"{skates[f]:+.1f}" for f in LOCOMOTION)
                + f": {verdict(max(skates.values()) <= SKATE_MARGIN)}",
                f"largest {max(pops[source]):.2f}, {within_seam_limit(pops[source])} of {len(pops[source])} "
                f"walks within: {verdict(max(pops[source]) <= SEAM_POP_LIMIT)}",
                f"largest {ratios[fastest]:.3f} ({fastest}): {verdict(ratios[fastest] <= PEAK_RATIO)}",
            ]
        )
    names = [
        f"median float ≤ {FLOAT_LIMIT_CM:g} cm in every family",
        f"no vertex below −{FLOAT_LIMIT_CM:g} cm",
        f"skating within {SKATE_MARGIN:g} points of the corpus, walk / jog / run (generated − corpus)",
        f"seam pop ≤ {SEAM_POP_LIMIT:g} × the clip's median at every seam",
        f"peak joint speed ≤ {PEAK_RATIO:g} × the corpus's, every family",
    ]
    result = [(name, raw, cleaned) for name, raw, cleaned in zip(names, *rows, strict=True)]
    result.append(
        (f"cleanup ≤ {COST_SHARE:g} % of a one-body generate", "—", f"{share:.0f} %: {verdict(share <= COST_SHARE)}")
    )
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", default=None)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    model = Odoriko.from_pretrained(args.checkpoint)
    bodies = {shape.gender: BodyModel.load(shape.gender) for shape in BODIES}
    table = family_rows(model, bodies, args.seeds)
    readings = seam_rows(model, bodies, args.seeds)
    generate_s, clean_s = cost(model, bodies)
    share = 100 * clean_s / generate_s

    described = "; ".join(f"{s.gender} β0 {s.betas[0]:g}, β1 {s.betas[1]:g}" for s in BODIES)
    print(
        f"Bodies: {described} (other βs 0); {args.seeds} seeds each; {FRAMES} frames; prompts: "
        + "; ".join(f'{f} "{p}"' if p else f"{f}: music only ({SONG})" for f, p in PROMPTS.items())
        + f". Corpus: the family's generator on the same bodies. {LEGEND}\n"
    )
    print(
        "\n".join(
            summary_table("family: source", {f"{f}: {s}": row for f, rows in table.items() for s, row in rows.items()})
        )
    )
    seconds = SEAM_FRAMES / MOTION_FPS
    print(f"\nSeam pop of {seconds:g} s walks (seam at frame {window_seams(SEAM_FRAMES)[0]}), per seed and body:\n")
    print(
        f"| walks | seam pop | median | largest | within {SEAM_POP_LIMIT:g} × | frames away from the seam over "
        f"{SEAM_POP_LIMIT:g} × (%), median / mean |\n|---|---|---:|---:|---:|---:|"
    )
    for source, found in readings.items():
        pops = [pop for pop, _ in found]
        background = 100 * np.array([share for _, share in found])
        print(
            f"| {source} | {' '.join(f'{p:.2f}' for p in pops)} | {np.median(pops):.2f} | {max(pops):.2f} | "
            f"{within_seam_limit(pops)}/{len(pops)} | {np.median(background):.0f} / {background.mean():.0f} |"
        )
    print(
        f"\nCost, one body, {FRAMES} frames, median of 5: raw generate {generate_s:.3f} s, cleanup {clean_s:.3f} s "
        f"({share:.0f} %).\n"
    )
    print("| target | raw (`--raw`) | cleaned (default) |\n|---|---|---|")
    for name, raw, cleaned in targets(table, readings, share):
        print(f"| {name} | {raw} | {cleaned} |")


if __name__ == "__main__":
    main()
