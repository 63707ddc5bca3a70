"""Which held-out conditions the results protocol draws: from the corpus past its training indices, or
from a real benchmark's test split, and how many of each."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from odoriko_core.data.corpus.sample import CorpusSample
from odoriko_core.data.sample import DatasetSample
from odoriko_core.diffusion.guidance import (
    GENERATION_GUIDANCE_MIN_TIMESTEP,
    GENERATION_GUIDANCE_SCALE,
    GENERATION_SHAPE_GUIDANCE,
)
from odoriko_core.evaluation.heldout import heldout_samples
from odoriko_core.motion import MAX_WINDOW_FRAMES, MotionClip
from odoriko_core.pipeline import GENERATION_SMOOTHING, Odoriko

SAMPLER_ROWS = (("unipc", 1), ("unipc", 5), ("unipc", 10), ("unipc", 25), ("unipc", 50), ("ddim", 25))
"""The paper's Table 6."""
Values = dict[str, float]


@dataclass(frozen=True)
class ResultsConfig:
    captions: int = 96
    """Held-out captions of set A (set B, the real reference, is as large)."""
    dances: int = 48
    walks: int = 48
    estimations: int = 48
    sampler_captions: int = 48
    sampler_rows: tuple[tuple[str, int], ...] = SAMPLER_ROWS
    repeats: int = 3
    shape_rule_seeds: int = 10
    """Seeds of the shape-rule table (each generates every body of every rule once)."""
    seam_walks: int = 6
    """Held-out walk captions generated 14 s long (two windows) for the physical table's seam pop."""
    steps: int = 25
    guidance: float = GENERATION_GUIDANCE_SCALE
    guidance_min_timestep: int = GENERATION_GUIDANCE_MIN_TIMESTEP
    shape_guidance: bool = GENERATION_SHAPE_GUIDANCE
    smoothing: float = GENERATION_SMOOTHING
    raw: bool = False
    """True: every section reads the network's motion, without the contact cleanup (`--raw`)."""
    corpus_seed: int = 0
    first_index: int = 100_000
    scan_limit: int = 60_000

    @classmethod
    def quick(cls) -> ResultsConfig:
        """For comparing checkpoints during training: a quarter of the text samples, half the dances, one
        repeat, five shape-rule seeds, three long walks, and no sampler table (Table 6 alone costs 4.6 guided
        25-step runs per caption)."""
        return cls(
            captions=64,
            dances=24,
            walks=32,
            estimations=24,
            sampler_rows=(),
            repeats=1,
            shape_rule_seeds=5,
            seam_walks=3,
        )


@dataclass(frozen=True)
class Condition:
    """One held-out clip with what conditions its generation: a corpus clip or a real dataset's."""

    index: int
    """Seeds the generation noise."""
    clip: MotionClip
    task: str
    captions: tuple[str, ...]
    families: tuple[str, ...] | None
    """The corpus's action families; None for real data, which has no such labels."""
    music_path: Path | None
    music_offset_s: float
    beat_frames: np.ndarray
    keypoints_2d: np.ndarray | None

    @classmethod
    def from_corpus(cls, sample: CorpusSample) -> Condition:
        return cls(
            index=sample.index,
            clip=sample.clip,
            task=sample.task,
            captions=sample.captions,
            families=("dance",) if sample.task == "m2d" else sample.families,
            music_path=sample.music_path,
            music_offset_s=sample.music_offset_s,
            beat_frames=sample.beat_frames,
            keypoints_2d=sample.keypoints_2d,
        )


@dataclass
class HeldOut:
    text_a: list[Condition] = field(default_factory=list)
    text_b: list[Condition] = field(default_factory=list)
    dances_a: list[Condition] = field(default_factory=list)
    dances_b: list[Condition] = field(default_factory=list)
    walks: list[Condition] = field(default_factory=list)
    estimations: list[Condition] = field(default_factory=list)

    def add(self, condition: Condition, config: ResultsConfig) -> None:
        """Alternate text and dance conditions between set A (generated) and set B (the real reference)."""
        if condition.task == "t2m":
            target = self.text_a if len(self.text_a) <= len(self.text_b) else self.text_b
            if len(target) < config.captions:
                target.append(condition)
        elif condition.task == "m2d":
            target = self.dances_a if len(self.dances_a) <= len(self.dances_b) else self.dances_b
            if len(target) < config.dances:
                target.append(condition)
        if condition.families == ("walk",) and len(self.walks) < config.walks:
            self.walks.append(condition)
        if condition.keypoints_2d is not None and len(self.estimations) < config.estimations:
            self.estimations.append(condition)


def collect(config: ResultsConfig) -> HeldOut:
    """Held-out corpus conditions past the training corpus's indices."""
    found = HeldOut()
    for sample in heldout_samples(config):
        found.add(Condition.from_corpus(sample), config)
        if (
            len(found.text_b) == config.captions
            and len(found.dances_b) == config.dances
            and len(found.walks) == config.walks
            and len(found.estimations) == config.estimations
        ):
            break
    return found


def collect_datasets(model: Odoriko, samples: Sequence[DatasetSample], config: ResultsConfig) -> HeldOut:
    """Real benchmark conditions (a dataset's test split): no action families, so R-Precision falls back
    to Guo et al.'s plain batches of 32 and the family and walk rows are left out; music beats come from
    the music encoder, as at generation."""
    found = HeldOut()
    for index, sample in enumerate(samples):
        beats = np.zeros(0, dtype=np.int64)
        if sample.music_path is not None:
            music = model.encode_music(sample.music_path, offset_s=sample.music_offset_s)
            beats = np.asarray(music.extras["beat_frames"])
        condition = Condition(
            index=index,
            clip=sample.clip.slice(0, min(sample.clip.num_frames, MAX_WINDOW_FRAMES)),
            task=sample.task,
            captions=tuple(sample.captions),
            families=None,
            music_path=sample.music_path,
            music_offset_s=sample.music_offset_s,
            beat_frames=beats[beats < MAX_WINDOW_FRAMES],
            keypoints_2d=None if sample.keypoints_2d is None else sample.keypoints_2d[:MAX_WINDOW_FRAMES],
        )
        found.add(condition, config)
    return found
