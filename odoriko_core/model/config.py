"""Model configurations: the SAMT generator, the lightweight estimation module, and the pair.

Defaults are the paper's (appendix A, Table "Transformer architecture details") with this project's
encoders (DESIGN.md): MiniLM text (384-d tokens and sentence embedding), librosa music (37-d),
OpenPose-18 keypoints (54-d). ``demo`` is the interactive CPU model shipped with the studio.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Literal, TypeVar

__all__ = ["EstimatorConfig", "OdorikoConfig", "SAMTConfig"]

_C = TypeVar("_C")


# Dimensions past this are no model this project could run; a config asking for one is refused before
# anything is built (a latent of 32768 would take gigabytes).
MAX_DIMENSION = 8192


def _from_dict(cls: type[_C], data: dict[str, Any]) -> _C:
    """Strict: unknown keys and values of the wrong JSON type are errors, so a typo in config.json cannot
    silently fall back, and a string where a number belongs fails here rather than deep in torch."""
    if not isinstance(data, dict):
        raise ValueError(f"{cls.__name__} must be a JSON object, got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = set(data) - set(fields)
    if unknown:
        raise ValueError(f"unknown {cls.__name__} keys: {sorted(unknown)}")
    for name, value in data.items():
        default = getattr(cls, name, None)
        expected = type(default) if default is not None else None
        if expected is bool and not isinstance(value, bool):
            raise ValueError(f"{cls.__name__}.{name} must be true or false, got {value!r}")
        if expected is int and (isinstance(value, bool) or not isinstance(value, int)):
            raise ValueError(f"{cls.__name__}.{name} must be an integer, got {value!r}")
        if expected is float and (isinstance(value, bool) or not isinstance(value, int | float)):
            raise ValueError(f"{cls.__name__}.{name} must be a number, got {value!r}")
        if expected is str and not isinstance(value, str):
            raise ValueError(f"{cls.__name__}.{name} must be a string, got {value!r}")
    return cls(**data)


def _check_sizes(config: object) -> None:
    """Every integer field is a size or a count: positive and at most MAX_DIMENSION. Dropout is a probability."""
    for item in dataclasses.fields(config):  # type: ignore[arg-type]
        value = getattr(config, item.name)
        if isinstance(value, int) and not isinstance(value, bool) and not 1 <= value <= MAX_DIMENSION:
            raise ValueError(f"{type(config).__name__}.{item.name} must be in [1, {MAX_DIMENSION}], got {value}")
    dropout = config.dropout  # type: ignore[attr-defined]
    if not 0.0 <= dropout < 1.0:
        raise ValueError(f"{type(config).__name__}.dropout must be in [0, 1), got {dropout}")


def _check_attention(latent_dim: int, num_heads: int) -> None:
    if latent_dim % num_heads:
        raise ValueError(f"latent_dim {latent_dim} is not divisible by num_heads {num_heads}")


def _check_patch(frames_per_token: int) -> None:
    if not isinstance(frames_per_token, int) or frames_per_token < 1:
        raise ValueError(f"frames_per_token must be a positive integer, got {frames_per_token!r}")


@dataclass(frozen=True)
class SAMTConfig:
    """Shape-Aware Motion Transformer (the generator)."""

    motion_dim: int = 136
    """Per-frame motion features: [r_z, ṙ_x, ṙ_y, α̇] + 22 × 6D."""
    latent_dim: int = 512
    ff_dim: int = 1024
    num_heads: int = 4
    num_multimodal_blocks: int = 8
    """First half: MM-DiT joint attention of the motion stream with the text tokens."""
    num_refinement_blocks: int = 8
    """Second half: motion-centric, text tokens removed."""
    text_token_dim: int = 384
    """Token states of the text encoder (all-MiniLM-L6-v2: 384; T5-Base: 768)."""
    text_global_dim: int = 384
    """Sentence embedding (pooled MiniLM: 384; CLIP ViT-B: 512)."""
    music_dim: int = 37
    """librosa features at the motion frame rate: EDGE's baseline set and the beat phase (cos, sin)."""
    keypoint_dim: int = 54
    """18 OpenPose joints × (x, y, confidence)."""
    max_frames: int = 196
    frames_per_token: int = 1
    """Temporal patch size k (DiT's patchify along time): k = 1 is the paper's one token per frame."""
    max_text_tokens: int = 40
    dropout: float = 0.1
    num_betas: int = 10
    shape_conditioning: Literal["causal", "noncausal"] = "causal"
    """causal: gender token in the first half, β token in the second (the paper). noncausal: one token
    from [gender; β] fed to both halves (the appendix ablation)."""
    use_global_token: bool = True
    """Prepend (timestep + global condition) as a token, as the paper does. The same vector always
    drives the adaLN modulation; False keeps only that path (a DiT-style ablation)."""

    def __post_init__(self) -> None:
        _check_patch(self.frames_per_token)
        _check_sizes(self)
        _check_attention(self.latent_dim, self.num_heads)
        if self.shape_conditioning not in ("causal", "noncausal"):
            raise ValueError(f"shape_conditioning must be 'causal' or 'noncausal', got {self.shape_conditioning!r}")
        if self.num_multimodal_blocks < 1:
            raise ValueError("the gender/shape token needs at least one multimodal block")

    @classmethod
    def paper(cls) -> SAMTConfig:
        """Latent 512, FF 1024, 4 heads, 8 multimodal + 8 refinement blocks."""
        return cls()

    @classmethod
    def demo(cls) -> SAMTConfig:
        """The interactive CPU model: four frames a token (196 frames -> 49 tokens) pays for twice the
        width of the earlier one-token-per-frame demo (latent 128, 3 + 3 blocks, 1.47M parameters) at a
        lower sampling cost (benchmarks/bench_model.py). No dropout: the demo generator underfits its
        corpus rather than overfitting it, and on CPU dropout is costly (benchmarks/bench_training.py on a
        shared machine: 3.79 s per demo step with it, 2.89 s without; docs/training-notebook.md, run 11)."""
        return cls(
            latent_dim=256,
            ff_dim=512,
            num_heads=4,
            num_multimodal_blocks=3,
            num_refinement_blocks=3,
            frames_per_token=4,
            dropout=0.0,
        )

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SAMTConfig:
        return _from_dict(cls, data)


PROPORTION_NORMS = ("layer", "batch")


@dataclass(frozen=True)
class EstimatorConfig:
    """Lightweight video/keypoints-to-motion module (appendix A): refinement blocks only, no text."""

    motion_dim: int = 142
    """The 136-d representation plus the 6D camera-aligned root orientation."""
    latent_dim: int = 256
    ff_dim: int = 512
    num_heads: int = 4
    num_blocks: int = 4
    keypoint_dim: int = 54
    max_frames: int = 196
    frames_per_token: int = 1
    dropout: float = 0.1
    num_betas: int = 10
    proportion_norm: str = "layer"
    """How the 2D proportions are scaled before their adapter (`estimator.py`): "layer" across a window's
    features, as the checkpoints trained before it; "batch" per feature over the training windows, which
    keeps what the features share (a linear fit on the held-out clips tells gender 0.917 / 0.760 of the
    time from the two: benchmarks/probes/shape_from_proportions.py)."""
    proportion_shape_head: bool = False
    """Whether the proportions also reach gender and β̂ directly, beside the estimation token
    (`shape_tokens.ProportionShapeHead`); the checkpoints trained before it have none."""

    def __post_init__(self) -> None:
        _check_patch(self.frames_per_token)
        _check_sizes(self)
        _check_attention(self.latent_dim, self.num_heads)
        if self.proportion_norm not in PROPORTION_NORMS:
            raise ValueError(f"proportion_norm must be one of {PROPORTION_NORMS}, got {self.proportion_norm!r}")

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> EstimatorConfig:
        return _from_dict(cls, data)


@dataclass(frozen=True)
class OdorikoConfig:
    """Both networks of a checkpoint; this is what config.json stores."""

    generator: SAMTConfig = field(default_factory=SAMTConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)

    @classmethod
    def paper(cls) -> OdorikoConfig:
        return cls(generator=SAMTConfig.paper(), estimator=EstimatorConfig())

    @classmethod
    def demo(cls) -> OdorikoConfig:
        """The demo halves the estimator's width too (latent 128): at the paper's 256 it cost more CPU time
        per training step than the whole demo generator. Without dropout, as the generator (docs/training-notebook.md,
        run 11, has what it cost)."""
        estimator = EstimatorConfig(
            latent_dim=128, ff_dim=256, dropout=0.0, proportion_norm="batch", proportion_shape_head=True
        )
        return cls(generator=SAMTConfig.demo(), estimator=estimator)

    def to_dict(self) -> dict[str, Any]:
        return {"generator": self.generator.to_dict(), "estimator": self.estimator.to_dict()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> OdorikoConfig:
        if not isinstance(data, dict) or not {"generator", "estimator"} <= set(data):
            raise ValueError("OdorikoConfig must be a JSON object with 'generator' and 'estimator'")
        unknown = set(data) - {"generator", "estimator"}
        if unknown:
            raise ValueError(f"unknown OdorikoConfig keys: {sorted(unknown)}")
        return cls(
            generator=SAMTConfig.from_dict(data["generator"]),
            estimator=EstimatorConfig.from_dict(data["estimator"]),
        )
