"""Checkpoint directories: config.json + model.safetensors + normalisation statistics, never a pickle.

    <dir>/config.json                  model config, body model id, encoders, training summary
    <dir>/model.safetensors            inference weights (the EMA weights when trained)
    <dir>/stats_generation.safetensors  mean/std of the 136-d generation features
    <dir>/stats_estimation.safetensors  mean/std of the 142-d estimation features
    <dir>/stats_music.safetensors       mean/std of the 37-d music features

The directory is written to a temporary sibling and renamed into place, so a crash mid-save never
leaves a half-written checkpoint where a good one was.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError, safe_open
from safetensors.torch import load_file, save_file

from odoriko_core.io import MAX_CONFIG_BYTES, read_json
from odoriko_core.model import OdorikoModel
from odoriko_core.model.config import OdorikoConfig
from odoriko_core.motion.normalization import MotionStats

FORMAT = "odoriko-checkpoint"
FORMAT_VERSION = 1
DEMO_CHECKPOINT = Path(__file__).resolve().parents[1] / "assets" / "checkpoints" / "demo"


class CheckpointError(ValueError):
    """A checkpoint directory is missing, incomplete or of another format."""


@dataclass(frozen=True)
class Checkpoint:
    config: OdorikoConfig
    state_dict: dict[str, torch.Tensor]
    generation_stats: MotionStats
    estimation_stats: MotionStats
    music_stats: MotionStats
    body_model_id: str
    metadata: dict[str, Any] = field(default_factory=dict)


def weights_digest(checkpoint: Checkpoint) -> str:
    """The first 16 hex digits of a SHA-256 over the weights (names, dtypes, shapes, bytes, in name order):
    which weights made a motion, the same whatever folder or file they were loaded from."""
    digest = hashlib.sha256()
    for name in sorted(checkpoint.state_dict):
        tensor = checkpoint.state_dict[name].detach().cpu().contiguous()
        digest.update(f"{name}|{tensor.dtype}|{tuple(tensor.shape)}|".encode())
        digest.update(tensor.reshape(-1).view(torch.uint8).numpy().tobytes() if tensor.numel() else b"")
    return digest.hexdigest()[:16]


def save_checkpoint(checkpoint: Checkpoint, directory: Path) -> None:
    directory = Path(directory)
    directory.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{directory.name}.", dir=directory.parent))
    staging.chmod(0o755)
    try:
        config = {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "model": checkpoint.config.to_dict(),
            "body_model_id": checkpoint.body_model_id,
            "metadata": checkpoint.metadata,
        }
        (staging / "config.json").write_text(json.dumps(config, indent=2, sort_keys=True) + "\n")
        tensors = {name: tensor.detach().cpu().contiguous() for name, tensor in checkpoint.state_dict.items()}
        save_file(tensors, str(staging / "model.safetensors"))
        checkpoint.generation_stats.save(staging / "stats_generation.safetensors")
        checkpoint.estimation_stats.save(staging / "stats_estimation.safetensors")
        checkpoint.music_stats.save(staging / "stats_music.safetensors")
        if directory.exists():
            retired = directory.with_name(f".{directory.name}.old")
            shutil.rmtree(retired, ignore_errors=True)
            directory.rename(retired)
            staging.rename(directory)
            shutil.rmtree(retired, ignore_errors=True)
        else:
            staging.rename(directory)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _read_config(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise CheckpointError(f"{path.parent} is not a checkpoint: config.json missing")
    try:
        config = read_json(path, max_bytes=MAX_CONFIG_BYTES)
    except (OSError, ValueError) as error:
        raise CheckpointError(str(error)) from error
    if not isinstance(config, dict) or config.get("format") != FORMAT or config.get("version") != FORMAT_VERSION:
        raise CheckpointError(f"{path}: not an {FORMAT} v{FORMAT_VERSION} file")
    if not isinstance(config.get("metadata", {}), dict) or not isinstance(config.get("body_model_id", ""), str):
        raise CheckpointError(f"{path}: 'metadata' must be an object and 'body_model_id' a string")
    return config


def _check_weights(config: OdorikoConfig, path: Path) -> None:
    """The file's tensor names and shapes, read from its header, against the model the config describes
    (built on the meta device, so nothing is allocated): a mismatch fails before any weight is read."""
    with torch.device("meta"):
        expected = {name: tuple(tensor.shape) for name, tensor in OdorikoModel(config).state_dict().items()}
    try:
        with safe_open(str(path), framework="pt") as weights:
            found = {name: tuple(weights.get_slice(name).get_shape()) for name in weights.keys()}  # noqa: SIM118
    except (OSError, SafetensorError) as error:
        raise CheckpointError(f"{path}: unreadable ({error})") from error
    problems = [f"{name} missing" for name in sorted(set(expected) - set(found))]
    problems += [f"unexpected {name}" for name in sorted(set(found) - set(expected))]
    problems += [
        f"{name} is {found[name]}, the config needs {shape}"
        for name, shape in sorted(expected.items())
        if name in found and found[name] != shape
    ]
    if problems:
        more = f" (and {len(problems) - 3} more)" if len(problems) > 3 else ""
        raise CheckpointError(f"{path} does not fit its config.json: {'; '.join(problems[:3])}{more}")


def _load_stats(path: Path, dim: int) -> MotionStats:
    try:
        stats = MotionStats.load(path)
    except ValueError as error:
        raise CheckpointError(str(error)) from error
    if stats.dim != dim:
        raise CheckpointError(f"{path}: {stats.dim}-d statistics, the config's features are {dim}-d")
    return stats


def load_checkpoint(directory: Path) -> Checkpoint:
    """Read and check a checkpoint directory; every problem is a `CheckpointError` naming its file."""
    directory = Path(directory)
    config_path = directory / "config.json"
    config = _read_config(config_path)
    try:
        model_config = OdorikoConfig.from_dict(config.get("model"))  # type: ignore[arg-type]
    except (TypeError, ValueError) as error:
        raise CheckpointError(f"{config_path}: bad model config ({error})") from error
    weights = directory / "model.safetensors"
    _check_weights(model_config, weights)
    try:
        state_dict = load_file(str(weights))
    except (OSError, SafetensorError) as error:
        raise CheckpointError(f"{weights}: unreadable ({error})") from error
    return Checkpoint(
        config=model_config,
        state_dict=state_dict,
        generation_stats=_load_stats(directory / "stats_generation.safetensors", model_config.generator.motion_dim),
        estimation_stats=_load_stats(directory / "stats_estimation.safetensors", model_config.estimator.motion_dim),
        music_stats=_load_stats(directory / "stats_music.safetensors", model_config.generator.music_dim),
        body_model_id=str(config.get("body_model_id", "unknown")),
        metadata=dict(config.get("metadata", {})),
    )


def assemble(*, generator: Checkpoint, estimator: Checkpoint) -> Checkpoint:
    """One checkpoint from the generator half of one and the estimation half of another.

    The two networks share nothing but the body their β refer to, so a run that trained the generator
    alone (`--estimation-batch-size 0`) pairs with a previous checkpoint's estimator: config, weights and
    statistics of each half come from its source; the metadata is the generator's, with the estimator's
    under "estimator_from".
    """
    if generator.body_model_id != estimator.body_model_id:
        raise CheckpointError(
            f"the halves refer to different bodies: {generator.body_model_id!r} and {estimator.body_model_id!r}"
        )

    def half(checkpoint: Checkpoint, prefix: str) -> dict[str, torch.Tensor]:
        return {name: tensor for name, tensor in checkpoint.state_dict.items() if name.startswith(prefix)}

    return Checkpoint(
        config=OdorikoConfig(generator=generator.config.generator, estimator=estimator.config.estimator),
        state_dict={**half(generator, "generator."), **half(estimator, "estimator.")},
        generation_stats=generator.generation_stats,
        estimation_stats=estimator.estimation_stats,
        music_stats=generator.music_stats,
        body_model_id=generator.body_model_id,
        metadata={**generator.metadata, "estimator_from": estimator.metadata},
    )


STATS_TOLERANCE = 1e-4
"""How far two checkpoints' normalisation may differ, in standard deviations, to count as the same."""


def blend_generators(base: Checkpoint, tuned: Checkpoint, *, weight: float) -> Checkpoint:
    """`base` with its generator weights moved `weight` of the way to `tuned`'s: (1 − w)·base + w·tuned.

    A continuation from the same starting point trades some of what its start did well for what it
    learnt (in this project the walks' female/male differences for text fidelity); interpolating the two
    in weight space keeps part of each, as WiSE-FT does for fine-tuned classifiers. Both must be one
    generator architecture normalised by one corpus's statistics; the estimator is `base`'s.
    """
    if not 0.0 <= weight <= 1.0:
        raise ValueError(f"the blend weight must lie in [0, 1], got {weight}")
    if base.config.generator != tuned.config.generator:
        raise CheckpointError("the generators to blend have different configs")
    if base.body_model_id != tuned.body_model_id:
        raise CheckpointError(
            f"the generators refer to different bodies: {base.body_model_id!r}, {tuned.body_model_id!r}"
        )
    for name in ("generation_stats", "music_stats"):
        mine, theirs = getattr(base, name), getattr(tuned, name)
        # In units of the feature's spread: the same corpus prepared on another machine differs by ~1e-7.
        moved = torch.maximum((mine.mean - theirs.mean).abs(), (mine.std - theirs.std).abs()) / mine.std
        if moved.max() > STATS_TOLERANCE:
            raise CheckpointError(f"the generators to blend were normalised by different {name.replace('_', ' ')}")
    state_dict = dict(base.state_dict)
    for name, tensor in base.state_dict.items():
        if name.startswith("generator.") and tensor.is_floating_point():
            state_dict[name] = torch.lerp(tensor, tuned.state_dict[name].to(tensor.dtype), weight)
    return Checkpoint(
        config=base.config,
        state_dict=state_dict,
        generation_stats=base.generation_stats,
        estimation_stats=base.estimation_stats,
        music_stats=base.music_stats,
        body_model_id=base.body_model_id,
        metadata={**base.metadata, "blended_with": {"weight": weight, "metadata": tuned.metadata}},
    )
