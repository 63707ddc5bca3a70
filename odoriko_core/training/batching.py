"""Random training batches from prepared data: crops, padding with masks, conditions and shape modes.

Every random choice draws from the generator passed in, which the trainer seeds from (seed, step): a
step's batch is a pure function of those two numbers, so a resumed run sees exactly the batches an
uninterrupted one would, and every data-parallel rank can build the same global batch and take its share.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from odoriko_core.model.inputs import ConditionBatch, ShapeBatch, ShapeMode
from odoriko_core.motion import MAX_WINDOW_FRAMES
from odoriko_core.training.prepared import PreparedData, PreparedSample, music_window


@dataclass(frozen=True)
class Batch:
    x0: Tensor  # (B, T, D) normalised
    frame_mask: Tensor  # (B, T)
    conditions: ConditionBatch
    shape: ShapeBatch
    paired: bool = False
    """Rows i and i + B/2 are one performance on two bodies (`generation_batch(..., paired=True)`)."""

    def to(self, device: torch.device | str) -> Batch:
        return Batch(
            x0=self.x0.to(device),
            frame_mask=self.frame_mask.to(device),
            conditions=self.conditions.to(device),
            shape=self.shape.to(device),
            paired=self.paired,
        )


def _randint(high: int, generator: torch.Generator) -> int:
    return int(torch.randint(high, (1,), generator=generator))


def _crop(length: int, frames: int, generator: torch.Generator) -> int:
    return _randint(length - frames + 1, generator) if length > frames else 0


def _pad(rows: list[Tensor], length: int) -> Tensor:
    out = rows[0].new_zeros(len(rows), length, *rows[0].shape[1:])
    for index, row in enumerate(rows):
        out[index, : row.shape[0]] = row
    return out


def _frame_mask(lengths: list[int], length: int) -> Tensor:
    return torch.arange(length)[None] < torch.tensor(lengths)[:, None]


def generation_batch(
    data: PreparedData,
    indices: list[int],
    *,
    generator: torch.Generator,
    placeholder_probability: float = 0.1,
    music_only_probability: float = 0.0,
    text_token_drop_probability: float = 0.0,
    max_frames: int = MAX_WINDOW_FRAMES,
    paired: bool = False,
) -> Batch:
    """Text-to-motion and music-to-dance samples, possibly mixed, for the generator.

    With `paired`, the batch holds the samples and then their partners (`training.partners`): row
    i + n is row i's performance on another body, with row i's crop, caption, masked tokens, music and
    shape mode, so that the two rows differ by the body alone.

    A known shape is replaced by the placeholder token with `placeholder_probability`, so that token
    learns the shape-agnostic prior that neutral bodies and shape-unknown datasets use. A sample with
    both music and a caption keeps only the music with `music_only_probability`: dancing to a track with
    no prompt is how the studio and the evaluation ask for a dance, and a model that always had the
    caption beside the music never learned that case. Each caption token but the first ([CLS]) is masked
    out with `text_token_drop_probability`, so that the action cannot rest on one word alone.
    """
    samples = [data.samples[i] for i in indices]
    if paired and any(s.partner is None for s in samples):
        raise ValueError("a paired batch needs samples that have partners")
    music_only = torch.rand(len(samples), generator=generator) < music_only_probability
    motions, partner_motions, music, tokens, globals_, lengths = [], [], [], [], [], []
    has_text, has_music = [], []
    for sample, drop_caption in zip(samples, music_only.tolist(), strict=True):
        length = min(sample.motion.shape[0], max_frames)
        start = _crop(sample.motion.shape[0], length, generator)
        motions.append(data.generation_stats.normalize(sample.motion[start : start + length]))
        if paired:
            partner_motions.append(data.generation_stats.normalize(sample.partner.motion[start : start + length]))
        lengths.append(length)
        captioned = bool(sample.caption_ids) and not (drop_caption and sample.music_track is not None)
        has_text.append(captioned)
        if captioned:
            token_rows, global_row = data.captions[sample.caption_ids[_randint(len(sample.caption_ids), generator)]]
            tokens.append(token_rows.float())
            globals_.append(global_row)
        else:
            tokens.append(None)
            globals_.append(None)
        music_present = sample.music_track is not None
        has_music.append(music_present)
        music.append(
            data.music_stats.normalize(music_window(data, sample, start, length))
            if music_present
            else torch.zeros(length, data.music_stats.dim)
        )
    length = max(lengths)
    text: dict[str, Tensor] = {}
    if any(has_text):
        # Rows without a caption hold a masked dummy token; `has_text` tells the model to ignore them.
        template_tokens, template_global = next((t, g) for t, g in zip(tokens, globals_, strict=True) if t is not None)
        tokens = [t if t is not None else template_tokens.new_zeros(1, template_tokens.shape[1]) for t in tokens]
        globals_ = [g if g is not None else torch.zeros_like(template_global) for g in globals_]
        token_lengths = [row.shape[0] if present else 0 for row, present in zip(tokens, has_text, strict=True)]
        token_length = max(row.shape[0] for row in tokens)
        text_mask = _frame_mask(token_lengths, token_length)
        if text_token_drop_probability > 0:  # no draws otherwise, so runs without it replay exactly
            kept = torch.rand(text_mask.shape, generator=generator) >= text_token_drop_probability
            kept[:, 0] = True
            text_mask &= kept
        text = {
            "text_tokens": _twice(_pad(tokens, token_length), paired),
            "text_mask": _twice(text_mask, paired),
            "text_global": _twice(torch.stack(globals_), paired),
            "has_text": _twice(torch.tensor(has_text), paired),
        }
    music_given = any(has_music)
    rows = len(samples) * (2 if paired else 1)
    conditions = ConditionBatch.create(
        batch_size=rows,
        **text,
        music=_twice(_pad(music, length), paired) if music_given else None,
        has_music=_twice(torch.tensor(has_music), paired) if music_given else None,
    )
    known = torch.tensor([s.shape_known for s in samples]) & (
        torch.rand(len(samples), generator=generator) >= placeholder_probability
    )
    bodies = [(s.gender, s.betas) for s in samples] + (
        [(s.partner.gender, s.partner.betas) for s in samples] if paired else []
    )
    shape = ShapeBatch(
        mode=_twice(torch.where(known, int(ShapeMode.CONDITION), int(ShapeMode.PLACEHOLDER)), paired),
        gender=torch.tensor([gender for gender, _ in bodies]),
        betas=torch.stack([betas for _, betas in bodies]),
    )
    return Batch(
        x0=_pad(motions + partner_motions, length),
        frame_mask=_frame_mask(lengths * (2 if paired else 1), length),
        conditions=conditions,
        shape=shape,
        paired=paired,
    )


def _twice(rows: Tensor, paired: bool) -> Tensor:
    """The rows, and again for the partners when the batch is paired."""
    return torch.cat((rows, rows)) if paired else rows


def estimation_batch(
    data: PreparedData,
    indices: list[int],
    *,
    generator: torch.Generator,
    min_frames: int = 16,
    max_frames: int = MAX_WINDOW_FRAMES,
) -> Batch:
    """Keypoints-to-motion windows for the estimator; the true gender and β are the heads' targets."""
    samples: list[PreparedSample] = [data.samples[i] for i in indices]
    motions, keypoints, lengths = [], [], []
    for sample in samples:
        available = sample.estimation_motion.shape[0]
        length = min(available, min_frames + _randint(max_frames - min_frames + 1, generator))
        start = _crop(available, length, generator)
        motions.append(data.estimation_stats.normalize(sample.estimation_motion[start : start + length]))
        keypoints.append(sample.keypoints[start : start + length])
        lengths.append(length)
    length = max(lengths)
    conditions = ConditionBatch.create(keypoints=_pad(keypoints, length))
    shape = ShapeBatch(
        mode=torch.full((len(samples),), int(ShapeMode.ESTIMATE)),
        gender=torch.tensor([s.gender for s in samples]),
        betas=torch.stack([s.betas for s in samples]),
    )
    return Batch(x0=_pad(motions, length), frame_mask=_frame_mask(lengths, length), conditions=conditions, shape=shape)
