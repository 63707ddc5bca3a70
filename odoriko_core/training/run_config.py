"""Which model a training run trains: the rules that keep a resumed run on the model it began with."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from pathlib import Path

from odoriko_core.model.config import OdorikoConfig

__all__ = ["config_of_run"]


def config_of_run(
    out_dir: Path,
    *,
    requested: OdorikoConfig,
    init_from: OdorikoConfig | None = None,
    estimator_changes: Mapping[str, object] | None = None,
) -> OdorikoConfig:
    """A resumed run keeps the model it began with, so that a default changed since does not orphan it;
    a new run from `init_from` keeps that checkpoint's estimator, whose weights it starts from, with
    `estimator_changes` (--proportion-norm, --proportion-shape-head) replacing those fields of it.

    The flags name the generator (--config, --frames-per-token), which must match the run's; the
    estimator is the run's own (runs begun before `proportion_norm` existed keep their LayerNorm). A warm
    start into another estimator config would load its weights under another scaling of the proportions
    (the tensors have the same shapes, so nothing would complain).
    """
    changes = dict(estimator_changes or {})
    meta_path = out_dir / "training_state.json"
    if not meta_path.is_file():
        estimator = requested.estimator if init_from is None else init_from.estimator
        return dataclasses.replace(requested, estimator=dataclasses.replace(estimator, **changes))
    saved = OdorikoConfig.from_dict(json.loads(meta_path.read_text())["model_config"])
    if saved.generator != requested.generator:
        raise ValueError(f"{out_dir} holds a run of another generator config; use a new --out")
    differing = {
        name: getattr(saved.estimator, name)
        for name, value in changes.items()
        if getattr(saved.estimator, name) != value
    }
    if differing:
        raise ValueError(f"{out_dir} holds a run whose estimator has {differing}; use a new --out")
    return saved
