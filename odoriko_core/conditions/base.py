"""The one shape every condition takes on its way into the model, and the interface of its encoders.

Text yields a token stream (L, D) that the transformer concatenates with the motion tokens; music,
keypoints and video yield frame-aligned features (T, D) at the motion frame rate that adapters add to the
motion tokens. Each also yields a global vector (the paper's sequence-level conditioning token).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal, Protocol, runtime_checkable

import torch

Modality = Literal["text", "music", "keypoints", "video"]


class ConditionInputError(ValueError):
    """A user-supplied condition (prompt, audio file, keypoint file, video) cannot be used.

    The message is meant for the person who supplied it: the studio shows it verbatim.
    """


@dataclass(frozen=True)
class EncodedCondition:
    """One encoded condition.

    `frame_rate` is None for token streams (text) and the motion frame rate for frame-aligned features;
    `mask` marks valid tokens (text) or frames that carry a signal (keypoints: a person was seen).
    `extras` carries side information for metrics and the studio (beat frames, tempo, truncation).
    Tensors are on the CPU and must be treated as read-only: encoders may hand out cached instances.
    """

    modality: Modality
    tokens: torch.Tensor  # (L, D) or (T, D), float32
    mask: torch.Tensor  # (L,) or (T,), bool
    global_feature: torch.Tensor | None  # (G,), float32
    frame_rate: float | None = None
    extras: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.tokens.ndim != 2:
            raise ValueError(f"tokens must be (length, dim), got shape {tuple(self.tokens.shape)}")
        if self.mask.dtype != torch.bool or self.mask.shape != self.tokens.shape[:1]:
            raise ValueError(
                f"mask must be bool of shape ({self.tokens.shape[0]},), got {self.mask.dtype} {tuple(self.mask.shape)}"
            )
        if self.global_feature is not None and self.global_feature.ndim != 1:
            raise ValueError(f"global_feature must be 1-D, got shape {tuple(self.global_feature.shape)}")
        object.__setattr__(self, "extras", MappingProxyType(dict(self.extras)))

    @property
    def length(self) -> int:
        return int(self.tokens.shape[0])

    @property
    def dim(self) -> int:
        return int(self.tokens.shape[1])


@dataclass(frozen=True)
class PaddedConditions:
    """Conditions of one modality padded to a common length, as the model consumes them."""

    tokens: torch.Tensor  # (B, L, D)
    mask: torch.Tensor  # (B, L), False on padding
    global_feature: torch.Tensor | None  # (B, G)


def stack_conditions(conditions: Sequence[EncodedCondition]) -> PaddedConditions:
    """Zero-pad and stack conditions of one modality; padded positions are masked out."""
    if not conditions:
        raise ValueError("stack_conditions needs at least one condition")
    first = conditions[0]
    for condition in conditions[1:]:
        if condition.modality != first.modality or condition.dim != first.dim:
            raise ValueError(f"cannot batch {condition.modality}/{condition.dim}-d with {first.modality}/{first.dim}-d")
        if (condition.global_feature is None) != (first.global_feature is None):
            raise ValueError("cannot batch conditions with and without a global feature")
    length = max(condition.length for condition in conditions)
    tokens = first.tokens.new_zeros((len(conditions), length, first.dim))
    mask = torch.zeros((len(conditions), length), dtype=torch.bool)
    for row, condition in enumerate(conditions):
        tokens[row, : condition.length] = condition.tokens
        mask[row, : condition.length] = condition.mask
    globals_ = None
    if first.global_feature is not None:
        globals_ = torch.stack([condition.global_feature for condition in conditions])
    return PaddedConditions(tokens=tokens, mask=mask, global_feature=globals_)


@runtime_checkable
class ConditionEncoder(Protocol):
    """Turns one user input (a prompt, a path, an array) into an `EncodedCondition`.

    `token_dim` and `global_dim` let the model size its adapters before it sees any input.
    """

    modality: Modality
    token_dim: int
    global_dim: int | None

    def encode(self, source: Any, /) -> EncodedCondition: ...
