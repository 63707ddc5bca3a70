"""Hostile inputs at every boundary, one table per boundary: each case must end in the boundary's own
clear error (naming the problem), never a raw exception from deep inside a library."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest
import torch
from safetensors.torch import save_file

from odoriko_core.checkpoint import DEMO_CHECKPOINT, CheckpointError, load_checkpoint


# ------------------------------------------------------------------------------------------ checkpoints
def _config(directory: Path) -> dict:
    return json.loads((directory / "config.json").read_text())


def _write_config(directory: Path, config: object) -> None:
    (directory / "config.json").write_text(json.dumps(config))


def _edit_model(key: str, value: object) -> Callable[[Path], None]:
    def edit(directory: Path) -> None:
        config = _config(directory)
        config["model"]["generator"][key] = value
        _write_config(directory, config)

    return edit


def _nested(directory: Path) -> None:
    (directory / "config.json").write_text("[" * 100_000 + "]" * 100_000)


def _stats(name: str, dim: int) -> Callable[[Path], None]:
    def edit(directory: Path) -> None:
        save_file({"mean": torch.zeros(dim), "std": torch.ones(dim)}, str(directory / name))

    return edit


def _shrunk_weight(directory: Path) -> None:
    from safetensors.torch import load_file

    tensors = load_file(str(directory / "model.safetensors"))
    name = sorted(tensors)[0]
    tensors[name] = tensors[name].flatten()[:3].clone()
    save_file(tensors, str(directory / "model.safetensors"))


CHECKPOINT_CASES: list[tuple[str, Callable[[Path], None], str]] = [
    ("a JSON list", lambda d: _write_config(d, [1, 2]), "not an odoriko-checkpoint"),
    ("no model", lambda d: _write_config(d, {k: v for k, v in _config(d).items() if k != "model"}), "model config"),
    ("model is a list", lambda d: _write_config(d, {**_config(d), "model": []}), "model config"),
    ("not UTF-8", lambda d: (d / "config.json").write_bytes(b'{"format": "\xff\xfe"}'), "not UTF-8"),
    ("nested 100,000 deep", _nested, "nested too deeply"),
    ("metadata a list", lambda d: _write_config(d, {**_config(d), "metadata": [1]}), "'metadata' must be"),
    ("latent 32768", _edit_model("latent_dim", 32768), r"latent_dim must be in \[1, 8192\]"),
    ("latent as a string", _edit_model("latent_dim", "256"), "must be an integer"),
    ("patch size 0", _edit_model("frames_per_token", 0), "frames_per_token must be a positive integer"),
    ("dropout 2", _edit_model("dropout", 2.0), r"dropout must be in \[0, 1\)"),
    ("weights for another width", _edit_model("latent_dim", 96), "does not fit its config.json"),
    ("a cut weight", _shrunk_weight, "does not fit its config.json"),
    ("garbage weights", lambda d: (d / "model.safetensors").write_bytes(b"\x00" * 64), "model.safetensors"),
    ("10-d music statistics", _stats("stats_music.safetensors", 10), "10-d statistics"),
    ("no statistics", lambda d: (d / "stats_generation.safetensors").unlink(), "stats_generation"),
]


@pytest.mark.parametrize(("case", "spoil", "message"), CHECKPOINT_CASES, ids=[c[0] for c in CHECKPOINT_CASES])
def test_a_spoiled_checkpoint_is_a_checkpoint_error(
    tmp_path: Path, case: str, spoil: Callable[[Path], None], message: str
) -> None:
    directory = tmp_path / "checkpoint"
    shutil.copytree(DEMO_CHECKPOINT, directory)
    spoil(directory)
    with pytest.raises(CheckpointError, match=message):
        load_checkpoint(directory)
