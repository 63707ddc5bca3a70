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

import json
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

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


def load_checkpoint(directory: Path) -> Checkpoint:
    directory = Path(directory)
    config_path = directory / "config.json"
    if not config_path.is_file():
        raise CheckpointError(f"{directory} is not a checkpoint: config.json missing")
    try:
        config = json.loads(config_path.read_text())
    except json.JSONDecodeError as error:
        raise CheckpointError(f"{config_path}: invalid JSON ({error})") from error
    if config.get("format") != FORMAT or config.get("version") != FORMAT_VERSION:
        raise CheckpointError(f"{config_path}: not an {FORMAT} v{FORMAT_VERSION} file")
    try:
        state_dict = load_file(str(directory / "model.safetensors"))
    except (OSError, SafetensorError) as error:
        raise CheckpointError(f"{directory / 'model.safetensors'}: unreadable ({error})") from error
    return Checkpoint(
        config=OdorikoConfig.from_dict(config["model"]),
        state_dict=state_dict,
        generation_stats=MotionStats.load(directory / "stats_generation.safetensors"),
        estimation_stats=MotionStats.load(directory / "stats_estimation.safetensors"),
        music_stats=MotionStats.load(directory / "stats_music.safetensors"),
        body_model_id=str(config.get("body_model_id", "unknown")),
        metadata=dict(config.get("metadata", {})),
    )
