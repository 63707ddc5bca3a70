"""Text to motion: R-Precision, MM-Dist, FID, Diversity, MultiModality, family and shape metrics for the
real row and the three shape rows; travel and jumps per family; the sampler table (the paper's Table 6)."""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from odoriko_core.data.corpus.generate import ALL_FAMILIES
from odoriko_core.evaluation.distribution import diversity, fid, mm_dist, multimodality, r_precision
from odoriko_core.evaluation.evaluators import EvaluatorSet
from odoriko_core.evaluation.heldout import generate_for
from odoriko_core.evaluation.results.heldout import Condition, HeldOut, ResultsConfig
from odoriko_core.evaluation.results.reader import SHAPE_COLUMNS, SHAPE_ROWS, Reader, ablation_shapes
from odoriko_core.evaluation.results.tables import REPEAT_SEED_STRIDE, Values, interval, markdown_table, over_repeats
from odoriko_core.evaluation.train_evaluators import caption_groups
from odoriko_core.motion import MotionClip
from odoriko_core.motion.biomechanics import jump_height, pelvis_range, travel


def text_values(
    reader: Reader,
    text: np.ndarray,
    groups: np.ndarray | None,
    clips: Sequence[MotionClip],
    reference: np.ndarray,
    rng_seed: int,
) -> tuple[Values, np.ndarray]:
    """The embedding metrics of clips made for the captions embedded as `text` (row i for clip i), and the
    clips' embeddings; `reference` holds the real set B's embeddings (FID)."""
    motion = reader.text_motion.embed_clips(clips)
    r_at = np.full(3, np.nan)
    if _ranks_in_batches_of_32(groups, len(text)):
        r_at = r_precision(text, motion, distractor_groups=groups, rng=np.random.default_rng(rng_seed))
    values = {
        "r1": float(r_at[0]),
        "r2": float(r_at[1]),
        "r3": float(r_at[2]),
        "mm_dist": mm_dist(text, motion),
        "fid": fid(motion, reference),
        "diversity": diversity(motion, num_pairs=300, rng=np.random.default_rng(rng_seed)),
    }
    return values, motion


def _groups(samples: Sequence[Condition]) -> np.ndarray | None:
    """R-Precision's distractor groups: the action chains, where the data has them."""
    return None if any(s.families is None for s in samples) else caption_groups([s.families for s in samples])


def _ranks_in_batches_of_32(groups: np.ndarray | None, count: int) -> bool:
    """Whether R-Precision is defined: 32 pairs, or 31 distractors of other groups for every caption."""
    if groups is None:
        return count >= 32
    _, sizes = np.unique(groups, return_counts=True)
    return count - sizes.max() >= 31


def _family_accuracy(evaluators: EvaluatorSet, features: list[np.ndarray], samples: Sequence[Condition]) -> float:
    """Over single-action captions of the families the classifier knows: a family added to the corpus
    after the evaluators were trained (idle) is judged by its per-family measures instead."""
    names = evaluators.config.families
    single = [
        i for i, s in enumerate(samples) if s.families is not None and len(s.families) == 1 and s.families[0] in names
    ]
    if not single:
        return float("nan")
    predicted = evaluators.family_probabilities([features[i] for i in single]).argmax(-1)
    return float(np.mean([names[p] == samples[i].families[0] for p, i in zip(predicted, single, strict=True)]))


def text_to_motion(
    reader: Reader, held: HeldOut, config: ResultsConfig
) -> tuple[list[str], dict[str, Any], dict[str, list[MotionClip]]]:
    samples, reference_samples = held.text_a, held.text_b
    text = reader.text_motion.embed_texts([s.captions[0] for s in samples])
    groups = _groups(samples)
    reference = reader.text_motion.embed_clips([s.clip for s in reference_samples])
    truth = [s.clip.shape for s in samples]
    real_features = reader.features([s.clip for s in samples])
    real = {
        **text_values(reader, text, groups, [s.clip for s in samples], reference, 0)[0],
        "family_acc": _family_accuracy(reader.evaluators, real_features, samples),
        **reader.shape_metrics(real_features, truth),
    }
    runs: list[dict[str, Values]] = []
    embeddings_by_caption: dict[int, list[np.ndarray]] = {i: [] for i in range(len(samples))}
    first_clips: dict[str, list[MotionClip]] = {row: [] for row in SHAPE_ROWS}
    for repeat in range(config.repeats):
        generated: dict[str, list[MotionClip]] = {row: [] for row in SHAPE_ROWS}
        for sample in samples:
            clips = generate_for(
                reader.model, sample, ablation_shapes(sample), config, seed=sample.index + REPEAT_SEED_STRIDE * repeat
            )
            for row, clip in zip(SHAPE_ROWS, clips, strict=True):
                generated[row].append(clip)
        run: dict[str, Values] = {}
        for row, clips in generated.items():
            features = reader.features(clips)
            values, embeddings = text_values(reader, text, groups, clips, reference, repeat)
            run[row] = {
                **values,
                "family_acc": _family_accuracy(reader.evaluators, features, samples),
                **reader.shape_metrics(features, truth),
            }
            if row == SHAPE_ROWS[0]:
                for i, embedding in enumerate(embeddings):
                    embeddings_by_caption[i].append(embedding)
        runs.append(run)
        if repeat == 0:
            first_clips = generated
    table = {"real": {k: interval([v]) for k, v in real.items()}, **over_repeats(runs)}
    if config.repeats > 1:
        modality = multimodality(
            [np.stack(v) for v in embeddings_by_caption.values()],
            num_pairs=config.repeats,
            rng=np.random.default_rng(0),
        )
        table[SHAPE_ROWS[0]]["multimodality"] = interval([modality])
    columns = {
        "r1": "R@1",
        "r2": "R@2",
        "r3": "R@3",
        "mm_dist": "MM-Dist",
        "fid": "FID",
        "diversity": "Diversity",
        "multimodality": "MModality",
        "family_acc": "family acc",
    }
    lines = [
        f"{len(samples)} held-out captions (set A), one clip per caption and row, {config.repeats} repeat(s); FID "
        f"against {len(reference_samples)} other held-out real clips (set B). R-Precision: each caption against "
        "its own motion and 31 distractors drawn from clips of *other* action chains (the corpus has 17 "
        "families, so a plain batch of 32 holds same-family captions whose motions are right answers too). "
        "Family accuracy: single-action captions only. Shape metrics: every row is scored against the held-out "
        "clip's true shape.",
        "",
        *markdown_table("motion", table, columns),
        "",
        *markdown_table("motion (shape awareness, Table 4)", table, SHAPE_COLUMNS),
    ]
    return lines, {"rows": table, "captions": len(samples)}, first_clips


def per_family(reader: Reader, samples: Sequence[Condition], generated: Sequence[MotionClip]) -> tuple[list[str], dict]:
    measures = {"travel": travel, "pelvis_range": pelvis_range, "jump": jump_height}
    by_family: dict[str, dict[str, dict[str, list[float]]]] = {}
    for sample, clip in zip(samples, generated, strict=True):
        if sample.families is None or len(sample.families) != 1:
            continue
        family = by_family.setdefault(
            sample.families[0], {"real": {m: [] for m in measures}, "gen": {m: [] for m in measures}}
        )
        for source, motion in (("real", sample.clip), ("gen", clip)):
            joints = reader.joints(motion)
            for name, measure in measures.items():
                family[source][name].append(measure(joints))
    summary: dict[str, Any] = {}
    for family in ALL_FAMILIES:
        if family in by_family:
            stats = by_family[family]
            summary[family] = {"clips": len(stats["real"]["travel"])}
            for name in measures:
                real, gen = float(np.mean(stats["real"][name])), float(np.mean(stats["gen"][name]))
                ratio = gen / real if real >= MEASURABLE_M else float("nan")
                summary[family][name] = {"real": real, "generated": gen, "ratio": ratio}
    return per_family_lines(summary), summary


MEASURABLE_M = 0.05
"""Below 5 cm (an in-place action's travel, a squat's jump) a ratio to the corpus mean says nothing."""


def per_family_lines(summary: dict[str, Any]) -> list[str]:
    lines = [
        "Single-action held-out captions, true-shape row, first repeat; in brackets generated / real, where the "
        f"real mean is at least {100 * MEASURABLE_M:.0f} cm (the target is within ±25 %).",
        "",
        "| family | clips | travel real (m) | travel generated | pelvis range real (m) | pelvis range generated "
        "| jump real (m) | jump generated |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for family, stats in summary.items():
        cells = []
        for name in ("travel", "pelvis_range", "jump"):
            value = stats[name]
            ratio = f" ({value['ratio']:.2f})" if np.isfinite(value["ratio"]) else ""
            cells += [f"{value['real']:.2f}", f"{value['generated']:.2f}{ratio}"]
        lines.append(f"| {family} | {stats['clips']} | " + " | ".join(cells) + " |")
    return lines


def samplers(reader: Reader, held: HeldOut, config: ResultsConfig) -> tuple[list[str], dict[str, Any]]:
    samples = held.text_a[: config.sampler_captions]
    text = reader.text_motion.embed_texts([s.captions[0] for s in samples])
    groups = _groups(samples)
    reference = reader.text_motion.embed_clips([s.clip for s in held.text_b])
    truth = [s.clip.shape for s in samples]
    table: dict[str, dict[str, dict[str, float | int]]] = {}
    for sampler, steps in config.sampler_rows:
        seconds, clips = [], []
        for sample in samples:
            started = time.perf_counter()
            clips.append(
                generate_for(
                    reader.model, sample, [sample.clip.shape], config, seed=sample.index, sampler=sampler, steps=steps
                )[0]
            )
            seconds.append(time.perf_counter() - started)
        values = text_values(reader, text, groups, clips, reference, 0)[0]
        values.update(reader.shape_metrics(reader.features(clips), truth))
        values["seconds"] = float(np.median(seconds))
        table[f"{sampler.upper()} {steps}"] = {k: interval([v]) for k, v in values.items()}
    columns = {"fid": "FID", "r3": "R@3", "gender_acc": "Gender Acc", "bin_acc": "β-bin Acc", "seconds": "s / sample"}
    lines = [
        f"{len(samples)} held-out captions, true shape, one body per call; time is the median wall time of "
        "`Odoriko.generate` for one clip (text encoding, sampling, decoding, grounding).",
        "",
        *markdown_table("sampler", table, columns),
    ]
    return lines, {"rows": table, "captions": len(samples)}
