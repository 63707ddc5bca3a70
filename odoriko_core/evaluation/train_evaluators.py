"""`odoriko train-evaluators`: fit the five frozen evaluators on the corpus's training split.

Deterministic: every batch, crop and initialisation is drawn from generators seeded by the config's
seed, so one machine rebuilds the same weights. Shape and family evaluators see random crops of
40–196 frames (a generated clip can be any length the generator makes); the text–motion pair sees
whole clips, since a caption describes the whole clip. Each evaluator is then scored on the held-out
split's *real* clips, and the scores travel with the weights: an evaluator that cannot read real
clips cannot judge generated ones.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import torch
from torch import Tensor, nn

from odoriko_core.conditions import TextEncoder
from odoriko_core.data.corpus.generate import ALL_FAMILIES
from odoriko_core.data.corpus.sample import CorpusSample
from odoriko_core.evaluation.distribution import r_precision
from odoriko_core.evaluation.evaluators import EvaluatorConfig, EvaluatorSet, pad_features
from odoriko_core.evaluation.features import ReferenceSkeleton, evaluation_features
from odoriko_core.evaluation.shape import beta_bin_accuracy, beta_mae, fit_beta_bins, gender_accuracy

__all__ = ["EvaluatorTraining", "caption_groups", "heldout_report", "train_evaluators"]

log = logging.getLogger(__name__)
MIN_CROP = 40


@dataclass(frozen=True)
class EvaluatorTraining:
    steps: int = 1200
    """Per evaluator."""
    batch_size: int = 32
    learning_rate: float = 1e-3
    weight_decay: float = 0.01
    seed: int = 0


@dataclass(frozen=True)
class _Clip:
    features: np.ndarray  # (T, 67)
    is_male: int
    betas: np.ndarray  # (10,)
    families: tuple[str, ...]
    spans: tuple[tuple[int, int], ...]
    captions: tuple[str, ...]


def _clips(samples: Sequence[CorpusSample], skeleton: ReferenceSkeleton) -> list[_Clip]:
    return [
        _Clip(
            features=evaluation_features(sample.clip, skeleton),
            is_male=int(sample.clip.shape.gender == "male"),
            betas=sample.clip.shape.betas_array(),
            families=("dance",) if sample.task == "m2d" else sample.families,
            spans=((0, sample.clip.num_frames),) if sample.task == "m2d" else sample.action_spans,
            captions=sample.captions,
        )
        for sample in samples
    ]


def caption_groups(families: Sequence[tuple[str, ...]]) -> np.ndarray:
    """One integer per clip for its chain of families: R-Precision draws distractors from other chains."""
    names = {chain: i for i, chain in enumerate(sorted(set(families)))}
    return np.array([names[chain] for chain in families])


def _crop(features: np.ndarray, rng: np.random.Generator, *, start: int = 0, stop: int | None = None) -> np.ndarray:
    stop = len(features) if stop is None else stop
    length = stop - start
    if length <= MIN_CROP:
        return features[start:stop]
    size = int(rng.integers(MIN_CROP, min(length, 196) + 1))
    offset = start + int(rng.integers(0, length - size + 1))
    return features[offset : offset + size]


def _fit(
    network: nn.Module,
    draw: Callable[[np.random.Generator], tuple[list[np.ndarray], Any]],
    loss: Callable[[nn.Module, Tensor, Tensor, Any], Tensor],
    *,
    standardise: Callable[[Tensor], Tensor],
    config: EvaluatorTraining,
    seed_offset: int,
    name: str,
) -> list[float]:
    """AdamW with a linear decay to zero; returns the loss every 100 steps."""
    rng = np.random.default_rng([config.seed, seed_offset])
    torch.manual_seed(config.seed * 1000 + seed_offset)
    optimiser = torch.optim.AdamW(network.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay)
    schedule = torch.optim.lr_scheduler.LambdaLR(optimiser, lambda step: 1.0 - step / config.steps)
    network.train()
    curve: list[float] = []
    for step in range(config.steps):
        features, target = draw(rng)
        padded, mask = pad_features(features, max_frames=196)
        value = loss(network, standardise(padded), mask, target)
        optimiser.zero_grad(set_to_none=True)
        value.backward()
        nn.utils.clip_grad_norm_(network.parameters(), 1.0)
        optimiser.step()
        schedule.step()
        if step % 100 == 0 or step == config.steps - 1:
            curve.append(round(value.item(), 4))
            log.info("%s step %d loss %.4f", name, step, value.item())
    network.eval()
    return curve


def _sentence_embeddings(text_encoder: TextEncoder, captions: Sequence[str]) -> dict[str, Tensor]:
    unique = sorted(set(captions))
    return {caption: text_encoder.encode(caption).global_feature for caption in unique}


def train_evaluators(
    train_samples: Sequence[CorpusSample],
    heldout_samples: Sequence[CorpusSample],
    *,
    skeleton: ReferenceSkeleton,
    text_encoder: TextEncoder,
    config: EvaluatorConfig | None = None,
    training: EvaluatorTraining = EvaluatorTraining(),
    recipe: dict[str, Any] | None = None,
) -> EvaluatorSet:
    """All five evaluators, trained on `train_samples` and scored on `heldout_samples` (real clips)."""
    started = time.perf_counter()
    config = dataclasses.replace(config or EvaluatorConfig(), families=ALL_FAMILIES)
    clips = _clips(train_samples, skeleton)
    if len(clips) < training.batch_size:
        raise ValueError(f"{len(clips)} training clips; the evaluators need at least a batch ({training.batch_size})")
    frames = np.concatenate([c.features for c in clips])
    mean, std = torch.from_numpy(frames.mean(0)), torch.from_numpy(frames.std(0).clip(1e-3))
    bins = fit_beta_bins(np.stack([c.betas for c in clips]), num_clusters=config.num_beta_bins, seed=training.seed)
    evaluators = EvaluatorSet.create(config, feature_mean=mean, feature_std=std, bins=bins, seed=training.seed)
    family_index = {name: i for i, name in enumerate(config.families)}
    spans = [
        (c, start, stop, family_index[f]) for c in clips for f, (start, stop) in zip(c.families, c.spans, strict=True)
    ]
    bin_labels = {id(c): int(b) for c, b in zip(clips, bins.assign(np.stack([c.betas for c in clips])), strict=True)}
    embeddings = _sentence_embeddings(text_encoder, [caption for c in clips for caption in c.captions])
    curves: dict[str, list[float]] = {}

    def crops(rng: np.random.Generator) -> list[_Clip]:
        return [clips[i] for i in rng.integers(0, len(clips), training.batch_size)]

    def shape_draw(target: Callable[[_Clip], Any], dtype: torch.dtype) -> Callable:
        def draw(rng: np.random.Generator) -> tuple[list[np.ndarray], Tensor]:
            chosen = crops(rng)
            return [_crop(c.features, rng) for c in chosen], torch.tensor(
                np.array([target(c) for c in chosen]), dtype=dtype
            )

        return draw

    def draw_family(rng: np.random.Generator) -> tuple[list[np.ndarray], Tensor]:
        chosen = [spans[i] for i in rng.integers(0, len(spans), training.batch_size)]
        features = [_crop(c.features, rng, start=start, stop=stop) for c, start, stop, _ in chosen]
        return features, torch.tensor([label for *_, label in chosen])

    def draw_text(rng: np.random.Generator) -> tuple[list[np.ndarray], Tensor]:
        chosen = crops(rng)
        captions = [c.captions[int(rng.integers(len(c.captions)))] for c in chosen]
        return [c.features for c in chosen], torch.stack([embeddings[caption] for caption in captions])

    def contrastive(network: nn.Module, features: Tensor, mask: Tensor, sentences: Tensor) -> Tensor:
        motion, text = network.embed_motion(features, mask), network.embed_text(sentences)
        logits = motion @ text.T / network.log_temperature.exp().clamp_min(0.01)
        # A caption drawn twice in one batch is a positive of both clips, not a negative of either.
        same = (sentences[:, None] == sentences[None]).all(-1).float()
        target = same / same.sum(-1, keepdim=True)
        return 0.5 * (nn.functional.cross_entropy(logits, target) + nn.functional.cross_entropy(logits.T, target))

    def classify(network: nn.Module, features: Tensor, mask: Tensor, labels: Tensor) -> Tensor:
        return nn.functional.cross_entropy(network(features, mask), labels)

    def regress(network: nn.Module, features: Tensor, mask: Tensor, target: Tensor) -> Tensor:
        return nn.functional.mse_loss(network(features, mask), target)

    jobs: list[tuple[str, nn.Module, Callable, Callable]] = [
        ("text_motion", evaluators.text_motion, draw_text, contrastive),
        ("family", evaluators.family, draw_family, classify),
        ("gender", evaluators.gender, shape_draw(lambda c: c.is_male, torch.long), classify),
        ("betas", evaluators.betas, shape_draw(lambda c: c.betas, torch.float32), regress),
        ("beta_bin", evaluators.beta_bin, shape_draw(lambda c: bin_labels[id(c)], torch.long), classify),
    ]
    for offset, (name, network, draw, loss) in enumerate(jobs):
        curves[name] = _fit(
            network,
            draw,
            loss,
            standardise=evaluators.standardise,
            config=training,
            seed_offset=offset,
            name=name,
        )
    evaluators.metadata = {
        "corpus": recipe or {},
        "body_model_id": skeleton.body_model_id,
        "training": asdict(training),
        "train_clips": len(clips),
        "loss_curves": curves,
        "heldout_real": heldout_report(evaluators, heldout_samples, skeleton=skeleton, text_encoder=text_encoder),
        "train_seconds": round(time.perf_counter() - started, 1),
    }
    return evaluators


def heldout_report(
    evaluators: EvaluatorSet,
    samples: Sequence[CorpusSample],
    *,
    skeleton: ReferenceSkeleton,
    text_encoder: TextEncoder,
) -> dict[str, float | int]:
    """Each evaluator's accuracy on real clips it never saw (the held-out split, held-out captions)."""
    clips = _clips(samples, skeleton)
    features = [c.features for c in clips]
    is_male = np.array([c.is_male for c in clips])
    betas = np.stack([c.betas for c in clips])
    single = [i for i, c in enumerate(clips) if len(c.families) == 1]
    family_index = {name: i for i, name in enumerate(evaluators.config.families)}
    family_pred = evaluators.family_probabilities([features[i] for i in single]).argmax(-1)
    family_true = np.array([family_index[clips[i].families[0]] for i in single])
    captioned = [i for i, c in enumerate(clips) if c.families != ("dance",)]
    text = evaluators.text_embeddings(
        np.stack([text_encoder.encode(clips[i].captions[0]).global_feature.numpy() for i in captioned])
    )
    motion = evaluators.motion_embeddings([features[i] for i in captioned])
    groups = caption_groups([clips[i].families for i in captioned])
    r_other = r_precision(text, motion, distractor_groups=groups, rng=np.random.default_rng(0))
    r_any = r_precision(text, motion, rng=np.random.default_rng(0))
    return {
        "clips": len(clips),
        "gender_accuracy": round(gender_accuracy(evaluators.male_probability(features), is_male), 4),
        "beta_bin_accuracy": round(
            beta_bin_accuracy(evaluators.predicted_bins(features), betas, bins=evaluators.bins), 4
        ),
        "beta_mae": round(beta_mae(evaluators.predicted_betas(features), betas), 4),
        "beta_mae_of_zero": round(beta_mae(np.zeros_like(betas), betas), 4),
        "family_accuracy": round(float(np.mean(family_pred == family_true)), 4),
        "family_clips": len(single),
        "r_precision_other_families": [round(float(v), 4) for v in r_other],
        "r_precision_any": [round(float(v), 4) for v in r_any],
        "captioned_clips": len(captioned),
    }
