"""The learned evaluators: frozen networks that read motion the way the paper's metrics need.

Five evaluators share one motion-encoder architecture (the paper's appendix D uses one Transformer for
its three shape evaluators; this one is smaller, so that all five train in minutes on two CPU cores):

- ``text_motion``: a contrastive text–motion pair (Guo et al.'s role for HumanML3D): a motion encoder
  and an MLP over the packaged sentence encoder's pooled embedding, into one unit-norm space, for
  R-Precision, MM-Dist, FID, Diversity and MultiModality;
- ``family``: the action family of a motion (one of the corpus's 17);
- ``gender``, ``betas``, ``beta_bin``: the shape evaluators.

Every evaluator reads `features.evaluation_features` (root-relative joints on one reference skeleton),
standardised by the training set's statistics, which ship with the weights. `EvaluatorSet` loads and
saves the whole set as ``config.json`` + ``evaluators.safetensors``; nothing is unpickled.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import torch
from safetensors.torch import load_file, save_file
from torch import Tensor, nn

from odoriko_core.evaluation.features import EVALUATION_FEATURE_DIM, ReferenceSkeleton, evaluation_features
from odoriko_core.evaluation.shape import BetaBins
from odoriko_core.model.layers import sinusoidal_embedding
from odoriko_core.model.patches import patchify, token_mask

__all__ = [
    "EVALUATOR_FORMAT",
    "EvaluatorConfig",
    "EvaluatorSet",
    "MotionEncoder",
    "ShippedTextMotion",
    "TextMotionEmbedder",
    "TextMotionEvaluator",
]

EVALUATOR_FORMAT = "odoriko-evaluators"
WEIGHTS = "evaluators.safetensors"
CONFIG = "config.json"

if TYPE_CHECKING:
    from odoriko_core.conditions import TextEncoder
    from odoriko_core.motion import MotionClip


@dataclass(frozen=True)
class EvaluatorConfig:
    """One architecture for every evaluator; only the output head differs."""

    feature_dim: int = EVALUATION_FEATURE_DIM
    latent_dim: int = 96
    ff_dim: int = 192
    num_layers: int = 3
    num_heads: int = 4
    frames_per_token: int = 4
    """Patch tokens, as in the generator: 196 frames read as 49 tokens."""
    max_frames: int = 196
    dropout: float = 0.1
    text_dim: int = 384
    """The pooled sentence embedding (all-MiniLM-L6-v2)."""
    embedding_dim: int = 128
    """The joint text–motion space."""
    families: tuple[str, ...] = ()
    num_betas: int = 10
    num_beta_bins: int = 10

    def to_dict(self) -> dict[str, Any]:
        return {**dataclasses.asdict(self), "families": list(self.families)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> EvaluatorConfig:
        names = {f.name for f in dataclasses.fields(cls)}
        if set(data) - names:
            raise ValueError(f"unknown EvaluatorConfig keys: {sorted(set(data) - names)}")
        return cls(**{**data, "families": tuple(data.get("families", ()))})


class MotionEncoder(nn.Module):
    """Patch-token Transformer encoder with a classification token; padded frames are masked out."""

    def __init__(self, config: EvaluatorConfig, *, out_dim: int) -> None:
        super().__init__()
        self.config = config
        dim = config.latent_dim
        self.embed = nn.Linear(config.frames_per_token * (config.feature_dim + 1), dim)
        self.cls = nn.Parameter(torch.randn(dim) * 0.02)
        starts = torch.arange(0, config.max_frames, config.frames_per_token)
        self.register_buffer("positions", sinusoidal_embedding(starts, dim), persistent=False)
        layer = nn.TransformerEncoderLayer(
            dim, config.num_heads, config.ff_dim, config.dropout, activation="gelu", batch_first=True, norm_first=True
        )
        self.encoder = nn.TransformerEncoder(layer, config.num_layers, enable_nested_tensor=False)
        self.norm = nn.LayerNorm(dim)
        self.head = nn.Linear(dim, out_dim)

    def forward(self, features: Tensor, frame_mask: Tensor) -> Tensor:
        """features (B, T, F) standardised, frame_mask (B, T) -> (B, out_dim)."""
        if features.shape[1] > self.config.max_frames:
            raise ValueError(f"at most {self.config.max_frames} frames, got {features.shape[1]}")
        with_validity = torch.cat([features, frame_mask[..., None].to(features.dtype)], dim=-1)
        tokens = self.embed(patchify(with_validity, frame_mask, self.config.frames_per_token))
        tokens = tokens + self.positions[: tokens.shape[1]]
        h = torch.cat([self.cls.expand(tokens.shape[0], 1, -1), tokens], dim=1)
        valid = torch.cat(
            [frame_mask.new_ones(frame_mask.shape[0], 1), token_mask(frame_mask, self.config.frames_per_token)], 1
        )
        h = self.encoder(h, src_key_padding_mask=~valid)
        return self.head(self.norm(h[:, 0]))


class TextMotionEvaluator(nn.Module):
    """Motion and sentence embeddings in one unit-norm space; InfoNCE-trained (CLIP's objective)."""

    def __init__(self, config: EvaluatorConfig) -> None:
        super().__init__()
        self.motion = MotionEncoder(config, out_dim=config.embedding_dim)
        self.text = nn.Sequential(
            nn.Linear(config.text_dim, 2 * config.embedding_dim),
            nn.GELU(),
            nn.Linear(2 * config.embedding_dim, config.embedding_dim),
        )
        self.log_temperature = nn.Parameter(torch.tensor(math.log(0.07)))

    def embed_motion(self, features: Tensor, frame_mask: Tensor) -> Tensor:
        return nn.functional.normalize(self.motion(features, frame_mask), dim=-1)

    def embed_text(self, sentence_embeddings: Tensor) -> Tensor:
        return nn.functional.normalize(self.text(sentence_embeddings), dim=-1)


def pad_features(features: Sequence[np.ndarray], *, max_frames: int) -> tuple[Tensor, Tensor]:
    """Stack variable-length (T, F) arrays into (B, T_max, F) and a (B, T_max) mask; longer clips keep
    their first `max_frames` frames (the generator's window)."""
    if not features:
        raise ValueError("no clips to evaluate")
    lengths = [min(len(f), max_frames) for f in features]
    out = np.zeros((len(features), max(lengths), features[0].shape[1]), dtype=np.float32)
    mask = np.zeros(out.shape[:2], dtype=bool)
    for row, (f, length) in enumerate(zip(features, lengths, strict=True)):
        out[row, :length], mask[row, :length] = f[:length], True
    return torch.from_numpy(out), torch.from_numpy(mask)


@dataclass
class EvaluatorSet:
    """All five evaluators, their input statistics, the β bins, and where they came from.

    ``metadata`` records the corpus recipe and the body model the evaluators belong to, and each
    evaluator's accuracy on held-out real clips (`odoriko train-evaluators` fills it in).
    """

    config: EvaluatorConfig
    feature_mean: Tensor
    feature_std: Tensor
    bins: BetaBins
    text_motion: TextMotionEvaluator
    family: MotionEncoder
    gender: MotionEncoder
    betas: MotionEncoder
    beta_bin: MotionEncoder
    metadata: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def create(
        cls, config: EvaluatorConfig, *, feature_mean: Tensor, feature_std: Tensor, bins: BetaBins, seed: int
    ) -> EvaluatorSet:
        """Fresh networks, each initialised from its own seed so that training one never shifts another."""

        def seeded(offset: int, build: type[nn.Module], **kwargs: Any) -> Any:
            torch.manual_seed(seed * 100 + offset)
            return build(config, **kwargs)

        return cls(
            config=config,
            feature_mean=feature_mean.float(),
            feature_std=feature_std.float(),
            bins=bins,
            text_motion=seeded(0, TextMotionEvaluator),
            family=seeded(1, MotionEncoder, out_dim=len(config.families)),
            gender=seeded(2, MotionEncoder, out_dim=2),
            betas=seeded(3, MotionEncoder, out_dim=config.num_betas),
            beta_bin=seeded(4, MotionEncoder, out_dim=config.num_beta_bins),
        )

    def networks(self) -> dict[str, nn.Module]:
        return {
            "text_motion": self.text_motion,
            "family": self.family,
            "gender": self.gender,
            "betas": self.betas,
            "beta_bin": self.beta_bin,
        }

    def standardise(self, features: Tensor) -> Tensor:
        return (features - self.feature_mean) / self.feature_std

    # ---- reading motion -------------------------------------------------------------------------

    @torch.inference_mode()
    def _run(self, network: nn.Module, features: Sequence[np.ndarray], *, batch_size: int = 64) -> Tensor:
        network.eval()
        outputs = []
        for start in range(0, len(features), batch_size):
            padded, mask = pad_features(features[start : start + batch_size], max_frames=self.config.max_frames)
            outputs.append(network(self.standardise(padded), mask))
        return torch.cat(outputs)

    def motion_embeddings(self, features: Sequence[np.ndarray]) -> np.ndarray:
        """(N, embedding_dim) unit-norm motion embeddings of `evaluation_features` arrays."""
        return self._run(_MotionSide(self.text_motion), features).numpy()

    @torch.inference_mode()
    def text_embeddings(self, sentence_embeddings: np.ndarray) -> np.ndarray:
        """(N, embedding_dim) unit-norm text embeddings of pooled sentence-encoder features (N, 384)."""
        self.text_motion.eval()
        return self.text_motion.embed_text(torch.as_tensor(sentence_embeddings, dtype=torch.float32)).numpy()

    def family_probabilities(self, features: Sequence[np.ndarray]) -> np.ndarray:
        """(N, families) softmax over `config.families`."""
        return self._run(self.family, features).softmax(-1).numpy()

    def male_probability(self, features: Sequence[np.ndarray]) -> np.ndarray:
        return self._run(self.gender, features).softmax(-1)[:, 1].numpy()

    def predicted_betas(self, features: Sequence[np.ndarray]) -> np.ndarray:
        return self._run(self.betas, features).numpy().astype(np.float64)

    def predicted_bins(self, features: Sequence[np.ndarray]) -> np.ndarray:
        return self._run(self.beta_bin, features).argmax(-1).numpy()

    # ---- files ----------------------------------------------------------------------------------

    def save(self, directory: Path) -> None:
        """Write ``config.json`` and ``evaluators.safetensors`` atomically (temp file, then rename)."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        tensors = {
            "feature_mean": self.feature_mean.contiguous(),
            "feature_std": self.feature_std.contiguous(),
            **{
                f"bins.{item.name}": torch.from_numpy(np.ascontiguousarray(getattr(self.bins, item.name)))
                for item in dataclasses.fields(BetaBins)
            },
        }
        for name, network in self.networks().items():
            tensors.update({f"{name}.{key}": value.contiguous() for key, value in network.state_dict().items()})
        document = {
            "format": EVALUATOR_FORMAT,
            "version": 1,
            "config": self.config.to_dict(),
            "metadata": self.metadata,
        }
        weights_tmp, config_tmp = directory / f".{WEIGHTS}.tmp", directory / f".{CONFIG}.tmp"
        save_file(tensors, str(weights_tmp))
        config_tmp.write_text(json.dumps(document, indent=2, sort_keys=True) + "\n")
        weights_tmp.replace(directory / WEIGHTS)
        config_tmp.replace(directory / CONFIG)

    @classmethod
    def load(cls, directory: Path) -> EvaluatorSet:
        directory = Path(directory)
        if not (directory / CONFIG).is_file() or not (directory / WEIGHTS).is_file():
            raise FileNotFoundError(
                f"{directory} holds no evaluators ({CONFIG} and {WEIGHTS}); make them with `odoriko train-evaluators`"
            )
        document = json.loads((directory / CONFIG).read_text())
        if document.get("format") != EVALUATOR_FORMAT:
            raise ValueError(f"{directory / CONFIG} is not an {EVALUATOR_FORMAT} file")
        config = EvaluatorConfig.from_dict(document["config"])
        tensors = load_file(str(directory / WEIGHTS))
        bins = BetaBins(**{k[5:]: v.numpy().astype(np.float64) for k, v in tensors.items() if k.startswith("bins.")})
        evaluators = cls.create(
            config, feature_mean=tensors["feature_mean"], feature_std=tensors["feature_std"], bins=bins, seed=0
        )
        for name, network in evaluators.networks().items():
            prefix = f"{name}."
            network.load_state_dict({k[len(prefix) :]: v for k, v in tensors.items() if k.startswith(prefix)})
            network.eval()
        evaluators.metadata = document.get("metadata", {})
        return evaluators


class _MotionSide(nn.Module):
    """The text–motion evaluator's motion half as a plain (features, mask) -> embedding network."""

    def __init__(self, evaluator: TextMotionEvaluator) -> None:
        super().__init__()
        self.evaluator = evaluator

    def forward(self, features: Tensor, frame_mask: Tensor) -> Tensor:
        return self.evaluator.embed_motion(features, frame_mask)


class TextMotionEmbedder(Protocol):
    """What the text metrics (R-Precision, MM-Dist, FID, Diversity, MultiModality) read: captions and clips
    in one embedding space. `ShippedTextMotion` is this project's; an adapter over Guo et al.'s released
    HumanML3D evaluator (their 263-d features and GloVe vectors) would be another, passed to
    `run_protocol(text_motion=...)`."""

    def embed_texts(self, captions: Sequence[str]) -> np.ndarray: ...

    def embed_clips(self, clips: Sequence[MotionClip]) -> np.ndarray: ...


@dataclass(frozen=True)
class ShippedTextMotion:
    """The shipped text–motion evaluator behind `TextMotionEmbedder`: MiniLM sentences, reference-skeleton motion."""

    evaluators: EvaluatorSet
    text_encoder: TextEncoder
    skeleton: ReferenceSkeleton

    def embed_texts(self, captions: Sequence[str]) -> np.ndarray:
        sentences = np.stack([self.text_encoder.encode(caption).global_feature.numpy() for caption in captions])
        return self.evaluators.text_embeddings(sentences)

    def embed_clips(self, clips: Sequence[MotionClip]) -> np.ndarray:
        return self.evaluators.motion_embeddings([evaluation_features(clip, self.skeleton) for clip in clips])
