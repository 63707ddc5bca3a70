"""What the denoisers consume besides x_t and t: the condition batch and the shape batch.

Both carry per-sample flags so that one batch can mix tasks (text-to-motion, music-to-dance,
keypoints-to-motion, estimation), which is how the unified model is trained and how the studio
renders several bodies against one condition in a single forward.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
import torch
from torch import Tensor

from odoriko_core.body.shape import Shape

__all__ = ["ConditionBatch", "Gender", "ShapeBatch", "ShapeMode", "check_denoiser_inputs"]


class Gender(IntEnum):
    """Indices of the gender-token embedding; a neutral body has no token and uses PLACEHOLDER."""

    FEMALE = 0
    MALE = 1


class ShapeMode(IntEnum):
    """How a sample's shape token is instantiated (paper Sec. 3.3, "Operational Modes")."""

    CONDITION = 0
    """Gender and β are given: gender token in the multimodal half, β token in the refinement half."""
    ESTIMATE = 1
    """A learnable estimation token; its output is decoded to gender logits and β̂."""
    PLACEHOLDER = 2
    """Shape unknown (e.g. FineDance): a learnable token; gender and β are ignored."""


def _flags(flags: Tensor | None, *, present: bool, batch_size: int, device: torch.device) -> Tensor:
    if flags is None:
        return torch.full((batch_size,), present, dtype=torch.bool, device=device)
    if flags.dtype != torch.bool or flags.shape != (batch_size,):
        raise ValueError(
            f"presence flags must be bool of shape ({batch_size},), got {flags.dtype} {tuple(flags.shape)}"
        )
    if flags.any() and not present:
        raise ValueError("a presence flag is set for a modality whose features were not given")
    return flags


@dataclass(frozen=True)
class ConditionBatch:
    """Multimodal conditions for a batch of B samples, T frames.

    Build it with :meth:`create`, which fills the presence flags. A modality whose tensor is None is
    absent for every sample; ``has_*`` switches it off per sample (its tensor rows are then ignored, so
    they may hold anything). ``drop`` replaces a sample's whole condition by the learnable null condition
    ∅ (classifier-free guidance); a sample with no modality present is treated as dropped, so ∅ is the
    one unconditional input the model ever sees.
    """

    text_tokens: Tensor | None
    """(B, L, text_token_dim) token states of the text encoder."""
    text_mask: Tensor | None
    """(B, L) bool, True for real tokens."""
    text_global: Tensor | None
    """(B, text_global_dim) sentence embedding (CLIP in the paper, pooled MiniLM here)."""
    music: Tensor | None
    """(B, T, music_dim) music features resampled to the motion frame rate."""
    keypoints: Tensor | None
    """(B, T, keypoint_dim) 2D keypoints, already normalised by the caller."""
    has_text: Tensor
    has_music: Tensor
    has_keypoints: Tensor
    drop: Tensor
    """(B,) bool: use the null condition ∅ for this sample."""

    @classmethod
    def create(
        cls,
        *,
        batch_size: int | None = None,
        text_tokens: Tensor | None = None,
        text_mask: Tensor | None = None,
        text_global: Tensor | None = None,
        music: Tensor | None = None,
        keypoints: Tensor | None = None,
        has_text: Tensor | None = None,
        has_music: Tensor | None = None,
        has_keypoints: Tensor | None = None,
        drop: Tensor | None = None,
    ) -> ConditionBatch:
        """Fill omitted flags: a given modality is present for all samples, no sample is dropped.

        ``batch_size`` is needed only when no tensor is given (a purely unconditional batch).
        """
        given = [x for x in (text_tokens, text_global, music, keypoints, drop) if x is not None]
        if batch_size is None:
            if not given:
                raise ValueError("batch_size is required when no condition tensor is given")
            batch_size = given[0].shape[0]
        device = given[0].device if given else torch.device("cpu")
        if text_tokens is not None and text_mask is None:
            text_mask = torch.ones(text_tokens.shape[:2], dtype=torch.bool, device=device)
        has_text_features = text_tokens is not None or text_global is not None
        return cls(
            text_tokens=text_tokens,
            text_mask=text_mask,
            text_global=text_global,
            music=music,
            keypoints=keypoints,
            has_text=_flags(has_text, present=has_text_features, batch_size=batch_size, device=device),
            has_music=_flags(has_music, present=music is not None, batch_size=batch_size, device=device),
            has_keypoints=_flags(has_keypoints, present=keypoints is not None, batch_size=batch_size, device=device),
            drop=_flags(drop, present=drop is not None, batch_size=batch_size, device=device),
        )

    def __post_init__(self) -> None:
        batch = self.drop.shape[0]
        for name in ("has_text", "has_music", "has_keypoints", "drop"):
            flags = getattr(self, name)
            if flags.dtype != torch.bool or flags.shape != (batch,):
                raise ValueError(f"{name} must be bool of shape ({batch},), got {flags.dtype} {tuple(flags.shape)}")
        if (self.text_tokens is None) != (self.text_mask is None):
            raise ValueError("text_tokens and text_mask must be given together")
        if self.text_tokens is not None and (
            self.text_tokens.dim() != 3
            or self.text_tokens.shape[0] != batch
            or self.text_mask.shape != self.text_tokens.shape[:2]
            or self.text_mask.dtype != torch.bool
        ):
            raise ValueError("text_tokens must be (B, L, D) with a bool text_mask (B, L)")
        if self.text_global is not None and (self.text_global.dim() != 2 or self.text_global.shape[0] != batch):
            raise ValueError("text_global must be (B, D)")
        for name in ("music", "keypoints"):
            feats = getattr(self, name)
            if feats is not None and (feats.dim() != 3 or feats.shape[0] != batch):
                raise ValueError(f"{name} must be (B, T, D)")

    @property
    def batch_size(self) -> int:
        return self.drop.shape[0]

    @property
    def dropped(self) -> Tensor:
        """(B,) bool: samples that see ∅ — explicitly dropped, or with no modality present."""
        return self.drop | ~(self.has_text | self.has_music | self.has_keypoints)

    def with_drop(self, drop: Tensor) -> ConditionBatch:
        return dataclasses.replace(self, drop=drop)

    def to(self, device: torch.device | str) -> ConditionBatch:
        values = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        return ConditionBatch(**{k: None if v is None else v.to(device) for k, v in values.items()})

    @staticmethod
    def cat(batches: list[ConditionBatch]) -> ConditionBatch:
        """Concatenate along the batch; every batch must give the same modalities (same text length)."""
        merged = {}
        for field in dataclasses.fields(ConditionBatch):
            values = [getattr(b, field.name) for b in batches]
            if all(v is None for v in values):
                merged[field.name] = None
            elif any(v is None for v in values):
                raise ValueError(f"cannot concatenate batches where only some give {field.name}")
            else:
                merged[field.name] = torch.cat(values, dim=0)
        return ConditionBatch(**merged)


@dataclass(frozen=True)
class ShapeBatch:
    """Per-sample shape mode, gender index and β; gender/β rows are ignored outside CONDITION."""

    mode: Tensor
    """(B,) long, values of :class:`ShapeMode`."""
    gender: Tensor
    """(B,) long, values of :class:`Gender`."""
    betas: Tensor
    """(B, num_betas) float."""

    def __post_init__(self) -> None:
        batch = self.mode.shape[0]
        if self.mode.shape != (batch,) or self.gender.shape != (batch,) or self.betas.dim() != 2:
            raise ValueError("mode and gender must be (B,), betas (B, num_betas)")
        if self.betas.shape[0] != batch or self.mode.dtype != torch.long or self.gender.dtype != torch.long:
            raise ValueError("mode/gender must be long tensors and betas must have B rows")

    @classmethod
    def condition(cls, gender: Tensor, betas: Tensor) -> ShapeBatch:
        """Known bodies: gender (B,) long in {FEMALE, MALE}, betas (B, num_betas)."""
        return cls(mode=torch.full_like(gender, ShapeMode.CONDITION), gender=gender, betas=betas)

    @classmethod
    def from_shapes(cls, shapes: Sequence[Shape]) -> ShapeBatch:
        """Female and male bodies condition the model; a neutral body uses the placeholder token."""
        betas = torch.tensor(np.stack([shape.betas_array() for shape in shapes]), dtype=torch.float32)
        gender = torch.tensor([Gender.MALE if s.gender == "male" else Gender.FEMALE for s in shapes])
        conditioned = cls.condition(gender, betas)
        neutral = torch.tensor([shape.gender == "neutral" for shape in shapes])
        if not bool(neutral.any()):
            return conditioned
        return cls(
            mode=torch.where(neutral, cls.placeholder(len(shapes)).mode, conditioned.mode),
            gender=conditioned.gender,
            betas=conditioned.betas,
        )

    @classmethod
    def _unknown(cls, mode: ShapeMode, batch_size: int, num_betas: int, device: torch.device | str) -> ShapeBatch:
        return cls(
            mode=torch.full((batch_size,), int(mode), dtype=torch.long, device=device),
            gender=torch.zeros(batch_size, dtype=torch.long, device=device),
            betas=torch.zeros(batch_size, num_betas, device=device),
        )

    @classmethod
    def placeholder(cls, batch_size: int, *, num_betas: int = 10, device: torch.device | str = "cpu") -> ShapeBatch:
        return cls._unknown(ShapeMode.PLACEHOLDER, batch_size, num_betas, device)

    @classmethod
    def estimate(cls, batch_size: int, *, num_betas: int = 10, device: torch.device | str = "cpu") -> ShapeBatch:
        return cls._unknown(ShapeMode.ESTIMATE, batch_size, num_betas, device)

    @property
    def batch_size(self) -> int:
        return self.mode.shape[0]

    def known_as_placeholder(self) -> ShapeBatch:
        """Every known shape replaced by the placeholder token (estimation rows kept): the shape-free
        side of shape guidance."""
        known = self.mode == ShapeMode.CONDITION
        blank = ShapeBatch.placeholder(self.batch_size, num_betas=self.betas.shape[1], device=self.mode.device)
        return ShapeBatch(
            mode=torch.where(known, blank.mode, self.mode),
            gender=torch.where(known, blank.gender, self.gender),
            betas=torch.where(known[:, None], blank.betas.to(self.betas.dtype), self.betas),
        )

    def to(self, device: torch.device | str) -> ShapeBatch:
        return ShapeBatch(mode=self.mode.to(device), gender=self.gender.to(device), betas=self.betas.to(device))

    @staticmethod
    def cat(batches: list[ShapeBatch]) -> ShapeBatch:
        return ShapeBatch(
            mode=torch.cat([b.mode for b in batches]),
            gender=torch.cat([b.gender for b in batches]),
            betas=torch.cat([b.betas for b in batches]),
        )


def check_denoiser_inputs(
    x_t: Tensor, timesteps: Tensor, *, conditions: ConditionBatch, shape: ShapeBatch, frame_mask: Tensor
) -> None:
    """Shape checks shared by the denoisers, so a mis-built batch fails loudly instead of broadcasting."""
    if x_t.dim() != 3:
        raise ValueError(f"x_t must be (B, T, D), got {tuple(x_t.shape)}")
    batch, frames = x_t.shape[:2]
    if timesteps.shape != (batch,) or timesteps.is_floating_point():
        raise ValueError(
            f"timesteps must be integer of shape ({batch},), got {timesteps.dtype} {tuple(timesteps.shape)}"
        )
    if frame_mask.shape != (batch, frames) or frame_mask.dtype != torch.bool:
        raise ValueError(
            f"frame_mask must be bool of shape ({batch}, {frames}), got {frame_mask.dtype} {tuple(frame_mask.shape)}"
        )
    if conditions.batch_size != batch or shape.batch_size != batch:
        raise ValueError(f"conditions ({conditions.batch_size}) and shape ({shape.batch_size}) must have batch {batch}")
