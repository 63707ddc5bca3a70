"""Music to dance (FID_k, FID_g, Div_k, Div_g, BAS, beat hits and Table 4's shape metrics: Gender Acc, β-bin
Acc, β MAE, β PVE) and Table 5: HEA, HSA and MCD by gender for real and generated walks and dances."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from odoriko_core.evaluation import dance
from odoriko_core.evaluation.heldout import generate_for
from odoriko_core.evaluation.results.heldout import Condition, HeldOut, ResultsConfig
from odoriko_core.evaluation.results.reader import SHAPE_COLUMNS, SHAPE_ROWS, Reader, ablation_shapes
from odoriko_core.evaluation.results.tables import REPEAT_SEED_STRIDE, Values, interval, markdown_table, over_repeats
from odoriko_core.evaluation.shape import gender_accuracy
from odoriko_core.motion import MotionClip
from odoriko_core.motion.beats import beat_align_score, beat_hit_rate, kinematic_beats, paired_margin
from odoriko_core.motion.biomechanics import hip_excursion

TABLE5_MEASURES = ("HEA", "HSA", "MCD")


def _dance_values(
    reader: Reader, clips: Sequence[MotionClip], samples: Sequence[Condition], reference: dict[str, np.ndarray]
) -> tuple[Values, np.ndarray]:
    """The row's metrics, and its beat hit rate per dance (for the paired margin against shuffled music)."""
    joints = [reader.joints(clip) for clip in clips]
    kinetic = np.stack([dance.kinetic_features(j, fps=20.0) for j in joints])
    geometric = np.stack([dance.geometric_features(j) for j in joints])
    beats = [kinematic_beats(j) for j in joints]
    features = reader.features(clips)
    hits = np.array([beat_hit_rate(b, s.beat_frames) for b, s in zip(beats, samples, strict=True)])
    return {
        "fid_k": dance.fid_k(kinetic, reference["kinetic"]),
        "fid_g": dance.fid_g(geometric, reference["geometric"]),
        "div_k": dance.div_k(kinetic, reference=reference["kinetic"]),
        "div_g": dance.div_g(geometric, reference=reference["geometric"]),
        "bas": float(np.mean([beat_align_score(b, s.beat_frames) for b, s in zip(beats, samples, strict=True)])),
        "hits": float(hits.mean()),
        **reader.shape_metrics(features, [s.clip.shape for s in samples]),
    }, hits


def _constant_note(reference: dict[str, np.ndarray]) -> str:
    """How many features set B holds constant, left out of the normalised metrics (`dance._normalised`)."""
    counts = {name: int((~dance.varying_features(features)).sum()) for name, features in reference.items()}
    return f"constant in B and left out: {counts['kinetic']} kinetic, {counts['geometric']} geometric"


def music_to_dance(
    reader: Reader, held: HeldOut, config: ResultsConfig
) -> tuple[list[str], dict[str, Any], dict[str, list[MotionClip]]]:
    """The section's lines and dictionary, and the first repeat's clips by row (Table 5 and the physical
    table read them)."""
    samples = held.dances_a
    reference_joints = [reader.joints(s.clip) for s in held.dances_b]
    reference = {
        "kinetic": np.stack([dance.kinetic_features(j, fps=20.0) for j in reference_joints]),
        "geometric": np.stack([dance.geometric_features(j) for j in reference_joints]),
    }
    real, _ = _dance_values(reader, [s.clip for s in samples], samples, reference)
    rows = (*SHAPE_ROWS, "true shape, shuffled music")
    runs: list[dict[str, Values]] = []
    hits_with_music: list[np.ndarray] = []  # per repeat, each dance's hit rate with its own music
    hits_shuffled: list[np.ndarray] = []
    first: dict[str, list[MotionClip]] = {}
    shuffle = np.random.default_rng(config.corpus_seed)
    musics = [reader.model.encode_music(s.music_path, offset_s=s.music_offset_s) for s in samples]
    for repeat in range(config.repeats):
        generated: dict[str, list[MotionClip]] = {row: [] for row in rows}
        for sample, music in zip(samples, musics, strict=True):
            seed = sample.index + REPEAT_SEED_STRIDE * repeat
            for row, clip in zip(
                SHAPE_ROWS,
                generate_for(reader.model, sample, ablation_shapes(sample), config, seed=seed, music=music),
                strict=True,
            ):
                generated[row].append(clip)
            order = torch.as_tensor(shuffle.permutation(music.length))
            shuffled = dataclasses.replace(music, tokens=music.tokens[order], extras={})
            generated[rows[-1]].append(
                generate_for(reader.model, sample, [sample.clip.shape], config, seed=seed, music=shuffled)[0]
            )
        scored = {row: _dance_values(reader, clips, samples, reference) for row, clips in generated.items()}
        runs.append({row: values for row, (values, _) in scored.items()})
        hits_with_music.append(scored[SHAPE_ROWS[0]][1])
        hits_shuffled.append(scored[rows[-1]][1])
        if repeat == 0:
            first = generated
    table = {"real": {k: interval([v]) for k, v in real.items()}, **over_repeats(runs)}
    columns = {
        "fid_k": "FID_k",
        "fid_g": "FID_g",
        "div_k": "Div_k",
        "div_g": "Div_g",
        "bas": "BAS",
        "hits": "beat hits",
    }
    document: dict[str, Any] = {"rows": table, "dances": len(samples)}
    margin_lines: list[str] = []
    if len(samples) >= 2:
        margin, error = paired_margin(np.mean(hits_with_music, axis=0), np.mean(hits_shuffled, axis=0))
        document["beat_margin"] = {"margin": margin, "standard_error": error}
        ratio = f", {margin / error:.1f} standard errors" if error > 0 else ""
        margin_lines = [
            "",
            f"Beat hits with the real music against the shuffled, true shape, paired per dance (each dance's "
            f"rate averaged over the repeats): {margin:+.3f}, standard error {error:.3f} over {len(samples)} "
            f"dances{ratio}.",
        ]
    lines = [
        f"{len(samples)} held-out dances (set A), {config.repeats} repeat(s); FID_k/FID_g against {len(held.dances_b)} "
        "other held-out real dances (set B), features normalised by B's statistics (Bailando), over the features "
        f"that vary in B ({_constant_note(reference)}). BAS is Bailando's: "
        "the mean over music beats of exp(−d²/2σ²), σ = 3 frames, d the distance to the nearest kinematic beat. "
        "Beat hits: the fraction of kinematic beats within ±2 frames of a music beat; the shuffled row is the "
        "same music with its frames permuted in time. Shape metrics: every row is scored against the held-out "
        "dance's true shape, as in the text table.",
        *margin_lines,
        "",
        *markdown_table("dance", table, columns),
        "",
        *markdown_table("dance (shape awareness, Table 4)", table, SHAPE_COLUMNS),
    ]
    return lines, document, first


def biomechanics(
    reader: Reader, held: HeldOut, config: ResultsConfig, dances: Sequence[MotionClip]
) -> tuple[list[str], dict[str, Any]]:
    walks = [generate_for(reader.model, s, [s.clip.shape], config, seed=s.index)[0] for s in held.walks]
    sets = {
        ("walks", "real"): (held.walks, [s.clip for s in held.walks]),
        ("walks", "generated"): (held.walks, walks),
        ("dances", "real"): (held.dances_a, [s.clip for s in held.dances_a]),
        ("dances", "generated"): (held.dances_a, list(dances)),
    }
    sets = {key: value for key, value in sets.items() if value[0] and len(value[1]) == len(value[0])}
    lines = [
        "HEA, HSA, MCD (m) by gender, the paper's appendix formulas (walks in the treadmill frame, dances as "
        "they are), true-shape generation, first repeat. F/M: female mean over male mean; the corpus's "
        "direction is the real row's; *preserved* means the generated row has the same direction.",
        "",
        "| motion | source | clips | HEA F | HEA M | HEA F/M | HSA F | HSA M | HSA F/M | MCD F | MCD M | MCD F/M "
        "| Gender Acc |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    summary: dict[str, Any] = {}
    for (motion, source), (samples, clips) in sets.items():
        is_female = np.array([s.clip.shape.gender == "female" for s in samples])
        row: dict[str, Any] = dict(female_male(reader, samples, clips, walking=motion == "walks"))
        cells = [f"{row[n]['female']:.4f} | {row[n]['male']:.4f} | {row[n]['ratio']:.3f}" for n in TABLE5_MEASURES]
        row["gender_acc"] = gender_accuracy(reader.evaluators.male_probability(reader.features(clips)), ~is_female)
        summary[f"{motion}/{source}"] = row
        lines.append(f"| {motion} | {source} | {len(samples)} | " + " | ".join(cells) + f" | {row['gender_acc']:.3f} |")
    lines.append("")
    for motion in ("walks", "dances"):
        if f"{motion}/generated" not in summary:
            continue
        real, generated = summary[f"{motion}/real"], summary[f"{motion}/generated"]
        verdicts = []
        for name in TABLE5_MEASURES:
            generated[name]["preserved"], verdict = direction_verdict(
                name, real[name]["ratio"], generated[name]["ratio"]
            )
            verdicts.append(verdict)
        lines.append(f"- {motion}: " + "; ".join(verdicts) + ".")
    return lines, summary


def female_male(
    reader: Reader, samples: Sequence[Condition], clips: Sequence[MotionClip], *, walking: bool
) -> dict[str, dict[str, float]]:
    """Table 5's measures of clips made for `samples`: each one's female and male means, and F/M."""
    is_female = np.array([s.clip.shape.gender == "female" for s in samples])
    measures = [hip_excursion(reader.joints(clip), walking=walking) for clip in clips]
    means = {}
    for name in TABLE5_MEASURES:
        values = np.array([m[name] for m in measures])
        female, male = float(values[is_female].mean()), float(values[~is_female].mean())
        means[name] = {"female": female, "male": male, "ratio": female / male}
    return means


def direction_verdict(name: str, real_ratio: float, generated_ratio: float) -> tuple[bool | None, str]:
    """Table 5's check of one measure: whether the generated motion keeps the corpus's female/male direction,
    given the F/M ratios (female mean over male mean) of the real and the generated rows, and the sentence
    saying so; None where either ratio is undefined (no clips of one gender)."""
    ratios = f"(F/M {real_ratio:.3f} → {generated_ratio:.3f})"
    if not (np.isfinite(real_ratio) and np.isfinite(generated_ratio)):
        return None, f"{name} direction undefined {ratios}"
    female_larger = real_ratio > 1
    kept = (generated_ratio > 1) == female_larger
    verdict = "preserved" if kept else "NOT preserved"
    return kept, f"{name} {'F > M' if female_larger else 'F < M'} in the corpus, {verdict} {ratios}"
