"""The demo checkpoint's evaluation on held-out corpus conditions (issue: training, "must show").

Four measurements, each against a baseline that the model must beat to be doing its job:

1. prompts: one held-out caption paraphrase per action family, generated and drawn beside the corpus
   clip it came from (contact sheets), with the displacement and vertical range of both;
2. shape awareness, the paper's canonical-shape ablation: motions generated with the true shape versus
   with the canonical shape (male, β = 0), both performed by the true body, compared with the corpus
   rules' ground truth on stride length, jump height, and HEA/HSA/MCD by gender;
3. beats: the fraction of kinematic beats near music beats, with the real music versus the same music
   with its frames shuffled in time;
4. estimation: gender accuracy and β error from projected keypoints, versus always guessing the
   training mean.

Held-out conditions come from corpus indices the training run never generated (index ≥ `first_index`)
whose split is "heldout", so their caption templates were never seen either.

The four measurements stay in one file (past 400 lines) because they share the held-out draw, the
model's generation calls and the report: read top to bottom, the file is the protocol.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from odoriko_core.body import Shape
from odoriko_core.body.build import BETA_NAMES
from odoriko_core.data.corpus.contact_sheet import SheetRow, render
from odoriko_core.data.corpus.generate import ALL_FAMILIES, clip_rng
from odoriko_core.data.corpus.sample import CorpusSample
from odoriko_core.data.corpus.subject import sample_shape
from odoriko_core.diffusion.guidance import (
    GENERATION_GUIDANCE_MIN_TIMESTEP,
    GENERATION_GUIDANCE_SCALE,
    GENERATION_SHAPE_GUIDANCE,
)
from odoriko_core.evaluation.heldout import generate_for, heldout_samples
from odoriko_core.motion import MotionClip, clip_joints
from odoriko_core.motion.beats import beat_align_score, beat_hit_rate, kinematic_beats
from odoriko_core.motion.biomechanics import (
    gait_parameters,
    hip_ellipse_amplitude,
    hip_semi_major_axis,
    jump_height,
    mean_joint_acceleration,
    mediolateral_com_displacement,
    travel,
    treadmill_frame,
)
from odoriko_core.pipeline import GENERATION_SMOOTHING, Odoriko

JUMPS = ("jump_in_place", "jump_forward")


@dataclass(frozen=True)
class ProtocolConfig:
    corpus_seed: int = 0
    first_index: int = 100_000
    """First corpus index to scan; the training corpus used indices below its size."""
    scan_limit: int = 30_000
    """Scanning stops earlier, once every quota below is met."""
    walks: int = 96
    """Split by gender, 32 walks left about 16 clips per mean, too few to separate a shape effect from
    the spread of the generated gaits."""
    jumps: int = 32
    dances: int = 48
    """At 24 the hit rate's standard error (±0.03) was as large as the gap the check looks for."""
    estimations: int = 96
    training_indices: int = 4000
    """Indices of the training corpus, whose mean shape is the estimation baseline."""
    steps: int = 25
    guidance: float = GENERATION_GUIDANCE_SCALE
    guidance_min_timestep: int = GENERATION_GUIDANCE_MIN_TIMESTEP
    shape_guidance: bool = GENERATION_SHAPE_GUIDANCE
    smoothing: float = GENERATION_SMOOTHING
    """The pipeline's jitter filter; the beat check also reports the raw output (0)."""
    raw: bool = False
    """`Odoriko.generate`'s and `estimate`'s switch: True measures the network's motion without the
    contact cleanup and the windows' cross-fade."""


@dataclass
class Conditions:
    by_family: dict[str, CorpusSample]
    walks: list[CorpusSample]
    jumps: list[CorpusSample]
    dances: list[CorpusSample]
    any: list[CorpusSample]


def collect(config: ProtocolConfig) -> Conditions:
    found = Conditions(by_family={}, walks=[], jumps=[], dances=[], any=[])
    for sample in heldout_samples(config):
        families = sample.families
        if len(families) == 1 and families[0] not in found.by_family:
            found.by_family[families[0]] = sample
        if families == ("walk",) and len(found.walks) < config.walks:
            found.walks.append(sample)
        if len(families) == 1 and families[0] in JUMPS and len(found.jumps) < config.jumps:
            found.jumps.append(sample)
        if sample.task == "m2d" and len(found.dances) < config.dances:
            found.dances.append(sample)
        if len(found.any) < config.estimations:
            found.any.append(sample)
        if (
            len(found.by_family) == len(ALL_FAMILIES)
            and len(found.walks) == config.walks
            and len(found.jumps) == config.jumps
            and len(found.dances) == config.dances
        ):
            break
    return found


def _joints(model: Odoriko, clip: MotionClip) -> np.ndarray:
    return clip_joints(clip, model.body(clip.shape.gender)).numpy()


def _summary(joints: np.ndarray) -> str:
    pelvis = joints[:, 0]
    return f"travel {travel(joints):.2f} m, pelvis z {pelvis[:, 2].min():.2f}–{pelvis[:, 2].max():.2f} m"


def prompts(model: Odoriko, conditions: Conditions, config: ProtocolConfig, image_dir: Path) -> list[str]:
    rows = ["| family | held-out caption | corpus clip | generated |", "|---|---|---|---|"]
    for family in ALL_FAMILIES:
        sample = conditions.by_family.get(family)
        if sample is None:
            rows.append(f"| {family} | (no held-out single-action clip found) | | |")
            continue
        generated = generate_for(model, sample, [sample.clip.shape], config)[0]
        truth_joints, generated_joints = _joints(model, sample.clip), _joints(model, generated)
        caption = sample.captions[0] if sample.task == "t2m" else f"music: {sample.music_track}"
        render(
            [SheetRow("generated", generated_joints), SheetRow("corpus", truth_joints)],
            image_dir / f"{family}.png",
            title=f"{family}: {caption}",
        )
        rows.append(f"| {family} | {caption} | {_summary(truth_joints)} | {_summary(generated_joints)} |")
    return rows


def _gait(joints: np.ndarray) -> dict[str, float]:
    try:
        stride = gait_parameters(joints, fps=20.0).stride_length
    except ValueError:  # fewer than two plants of a foot: no stride to measure
        stride = float("nan")
    walker = treadmill_frame(joints)  # curved walks and generated ones that wander: take out the path
    return {
        "stride": stride,
        "HEA": hip_ellipse_amplitude(walker),
        "HSA": hip_semi_major_axis(walker),
        "MCD": mediolateral_com_displacement(walker),
    }


GENDERS = ("female", "male")
SOURCES = ("corpus", "true shape", "canonical shape")
LABELS = {"stride": "stride", "jump": "jump height", "HEA": "HEA", "HSA": "HSA", "MCD": "MCD"}


def _ratio(values: dict[str, list[float]]) -> float:
    return float(np.nanmean(values["female"]) / np.nanmean(values["male"]))


def _by_gender(label: str, stats: dict[str, dict[str, dict[str, list[float]]]], name: str) -> list[str]:
    """One row per gender: the corpus mean, then each generated mean with its signed error relative to it."""
    rows = []
    for gender in GENDERS:
        truth = float(np.nanmean(stats["corpus"][name][gender]))
        cells = [f"{truth:.3f}"]
        for source in SOURCES[1:]:
            mean = float(np.nanmean(stats[source][name][gender]))
            cells.append(f"{mean:.3f} ({100 * (mean / truth - 1):+.0f} %)")
        rows.append(f"| {label}, {gender} (m, mean) | " + " | ".join(cells) + " |")
    return rows


def shape_awareness(model: Odoriko, conditions: Conditions, config: ProtocolConfig) -> list[str]:
    """The paper's canonical-shape ablation: each held-out condition generated with the corpus clip's own
    shape and with the canonical one (male, β = 0), both measured on the clip's body. Per-gender means
    are the rules' statistics; the female / male ratios show whether the gender difference is kept."""
    canonical = Shape.canonical()
    names = ("stride", "HEA", "HSA", "MCD", "stride_error", "jump")
    stats = {source: {name: {gender: [] for gender in GENDERS} for name in names} for source in SOURCES}

    def measure(sample: CorpusSample) -> Iterator[tuple[str, np.ndarray]]:
        true_clip, canonical_clip = generate_for(model, sample, [sample.clip.shape, canonical], config)
        clips = (sample.clip, true_clip, canonical_clip.with_shape(sample.clip.shape))
        for source, clip in zip(SOURCES, clips, strict=True):
            yield source, _joints(model, clip)

    for sample in conditions.walks:
        gaits = {source: _gait(joints) for source, joints in measure(sample)}
        truth, gender = gaits["corpus"]["stride"], sample.clip.shape.gender
        for source, gait in gaits.items():
            for name, value in gait.items():
                stats[source][name][gender].append(value)
            stats[source]["stride_error"][gender].append(abs(gait["stride"] - truth) / truth)
    jump_errors: dict[str, list[float]] = {source: [] for source in SOURCES[1:]}
    for sample in conditions.jumps:
        heights = {source: jump_height(joints) for source, joints in measure(sample)}
        for source, height in heights.items():
            stats[source]["jump"][sample.clip.shape.gender].append(height)
            if source != "corpus":
                jump_errors[source].append(abs(height - heights["corpus"]))

    def both(values: dict[str, list[float]]) -> list[float]:
        return values["female"] + values["male"]

    def counted(name: str) -> str:
        values = stats["corpus"][name]
        return f"{len(both(values))} held-out clips ({len(values['female'])} female, {len(values['male'])} male)"

    rows = [
        f"Walks: {counted('HEA')}; jumps: {counted('jump')}. HEA, HSA and MCD are measured in the treadmill "
        "frame, which takes out each walk's path. In brackets: the error of the generated mean relative to "
        "the corpus mean.",
        "",
        "| measure | corpus (ground truth) | generated, true shape | generated, canonical shape |",
        "|---|---|---|---|",
    ]
    rows.append(
        "| stride length relative error vs corpus (mean) | 0 | "
        f"{np.nanmean(both(stats['true shape']['stride_error'])):.3f} | "
        f"{np.nanmean(both(stats['canonical shape']['stride_error'])):.3f} |"
    )
    strides = {source: both(stats[source]["stride"]) for source in SOURCES}
    rows.append(
        "| correlation of stride with the corpus stride | 1 | "
        f"{_correlation(strides['corpus'], strides['true shape']):.3f} | "
        f"{_correlation(strides['corpus'], strides['canonical shape']):.3f} |"
    )
    rows.append(
        f"| jump height absolute error vs corpus (m, mean) | 0 | {np.mean(jump_errors['true shape']):.3f} | "
        f"{np.mean(jump_errors['canonical shape']):.3f} |"
    )
    for name, label in LABELS.items():
        rows.extend(_by_gender(label, stats, name))
    for name, label in LABELS.items():
        rows.append(
            f"| {label} female / male ratio | "
            + " | ".join(f"{_ratio(stats[source][name]):.3f}" for source in SOURCES)
            + " |"
        )
    return rows


def _correlation(a: list[float], b: list[float]) -> float:
    a_array, b_array = np.asarray(a), np.asarray(b)
    valid = np.isfinite(a_array) & np.isfinite(b_array)
    if valid.sum() < 3:
        return float("nan")
    return float(np.corrcoef(a_array[valid], b_array[valid])[0, 1])


def beats(model: Odoriko, conditions: Conditions, config: ProtocolConfig) -> list[str]:
    sources = ("real music", "shuffled music")
    smoothings = (config.smoothing, 0.0) if config.smoothing else (0.0,)
    scores: dict[tuple[str, float], list[tuple[float, float, float]]] = {
        (source, smoothing): [] for smoothing in smoothings for source in sources
    }
    generator = np.random.default_rng(config.corpus_seed)
    for sample in conditions.dances:
        music = model.encode_music(sample.music_path, offset_s=sample.music_offset_s)
        order = torch.as_tensor(generator.permutation(music.length))
        by_source = {
            "real music": music,
            "shuffled music": dataclasses.replace(music, tokens=music.tokens[order], extras={}),
        }
        for source, smoothing in scores:
            filtered = dataclasses.replace(config, smoothing=smoothing)
            clip = generate_for(model, sample, [sample.clip.shape], filtered, music=by_source[source])[0]
            joints = _joints(model, clip)[:, :22]
            motion_beats = kinematic_beats(joints)
            scores[(source, smoothing)].append(
                (
                    beat_hit_rate(motion_beats, sample.beat_frames),
                    beat_align_score(motion_beats, sample.beat_frames),
                    100 * mean_joint_acceleration(joints),
                )
            )
    truth_joints = [_joints(model, s.clip)[:, :22] for s in conditions.dances]
    truth = [
        beat_hit_rate(kinematic_beats(joints), s.beat_frames)
        for joints, s in zip(truth_joints, conditions.dances, strict=True)
    ]
    truth_jitter = np.mean([100 * mean_joint_acceleration(j) for j in truth_joints])
    # Motion beats on every frame: the hit rate of beats placed without regard to the music.
    chance = [beat_hit_rate(np.arange(s.clip.num_frames), s.beat_frames) for s in conditions.dances]

    def output(smoothing: float) -> str:
        return f"smoothing {smoothing:g}" if smoothing else "raw output (smoothing 0)"

    rows = [
        f"{len(conditions.dances)} held-out dances; music beats from librosa; motion beats = minima of mean "
        "joint speed; a hit is within ±2 frames (0.1 s); ± is the standard error over the dances. Jitter is "
        "the mean joint acceleration: spurious speed minima from a jerky motion land anywhere. The pipeline "
        f"filters the generated motion with a Gaussian of σ = {config.smoothing:g} frame (`smoothing`)"
        + ("; the raw rows are the network's output from the same noise." if config.smoothing else "."),
        "",
        "| condition | motion beats near music beats | Beat Align Score | jitter (cm/frame²) |",
        "|---|---|---|---|",
        f"| corpus dances (ground truth) | {np.mean(truth):.3f} ± {_standard_error(truth):.3f} | "
        f"| {truth_jitter:.2f} |",
        f"| chance (motion beats placed at random) | {np.mean(chance):.3f} | | |",
    ]
    for (source, smoothing), values in scores.items():
        hits, bas, jitter = np.mean(values, axis=0)
        spread = _standard_error([value[0] for value in values])
        rows.append(
            f"| generated, {source}, {output(smoothing)} | {hits:.3f} ± {spread:.3f} | {bas:.3f} | {jitter:.2f} |"
        )
    rows.append("")
    for smoothing in smoothings:
        pairs = zip(scores[("real music", smoothing)], scores[("shuffled music", smoothing)], strict=True)
        gap = [real[0] - shuffled[0] for real, shuffled in pairs]
        rows.append(
            f"- Real minus shuffled music, dance by dance, {output(smoothing)}: "
            f"{np.mean(gap):+.3f} ± {_standard_error(gap):.3f}."
        )
    return rows


def _standard_error(values: list[float]) -> float:
    return float(np.std(values, ddof=1) / np.sqrt(len(values))) if len(values) > 1 else float("nan")


def estimation(model: Odoriko, conditions: Conditions, config: ProtocolConfig) -> list[str]:
    training = [sample_shape(_after_split(config.corpus_seed, i)) for i in range(config.training_indices)]
    mean_betas = np.mean([s.betas_array() for s in training], axis=0)
    majority = max(("female", "male"), key=lambda g: sum(s.gender == g for s in training))
    correct, errors, baseline_errors, baseline_correct = [], [], [], []
    for sample in conditions.any:
        result = model.estimate(keypoints=sample.keypoints_2d, steps=config.steps, seed=sample.index, raw=config.raw)
        truth = sample.clip.shape
        correct.append(result.shape.gender == truth.gender)
        errors.append(np.abs(result.shape.betas_array() - truth.betas_array()))
        baseline_correct.append(majority == truth.gender)
        baseline_errors.append(np.abs(mean_betas - truth.betas_array()))
    per_beta, baseline_per_beta = np.mean(errors, axis=0), np.mean(baseline_errors, axis=0)
    return [
        f"{len(conditions.any)} held-out clips, keypoints projected through the corpus's random cameras "
        "with detector noise.",
        "",
        "| estimator | gender accuracy | β mean absolute error |",
        "|---|---|---|",
        f"| Odoriko estimator | {np.mean(correct):.3f} | {per_beta.mean():.3f} |",
        f"| training mean (majority gender {majority}, mean β) | {np.mean(baseline_correct):.3f} | "
        f"{baseline_per_beta.mean():.3f} |",
        "",
        "Per β component (mean absolute error; the bundled body's names):",
        "",
        "| | " + " | ".join(f"β{i} {name}" for i, name in enumerate(BETA_NAMES)) + " |",
        "|---|" + "---:|" * len(BETA_NAMES),
        "| Odoriko estimator | " + " | ".join(f"{value:.2f}" for value in per_beta) + " |",
        "| training mean | " + " | ".join(f"{value:.2f}" for value in baseline_per_beta) + " |",
    ]


def _after_split(seed: int, index: int) -> np.random.Generator:
    """A clip's stream positioned where `generate_clip` draws its shape (after the split draw)."""
    rng = clip_rng(seed, index)
    rng.random()
    return rng


def run(model: Odoriko, *, config: ProtocolConfig = ProtocolConfig(), image_dir: Path) -> str:
    conditions = collect(config)
    sections = [
        ("Prompts: one held-out caption per action family", prompts(model, conditions, config, image_dir)),
        ("Shape awareness: true shape vs the canonical shape", shape_awareness(model, conditions, config)),
        ("Music-to-dance beat alignment", beats(model, conditions, config)),
        ("Shape estimation from keypoints", estimation(model, conditions, config)),
    ]
    return "\n\n".join(f"### {title}\n\n" + "\n".join(rows) for title, rows in sections) + "\n"
