"""Per-feature normalisation statistics: a saved object that travels with each checkpoint."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

from odoriko_core.io import atomic_path

# Features that barely vary (a joint the data never bends) must not be blown up by a tiny std.
MIN_STD = 1e-2


@dataclass(frozen=True)
class MotionStats:
    mean: torch.Tensor  # (D,)
    std: torch.Tensor  # (D,)

    def __post_init__(self) -> None:
        if self.mean.ndim != 1 or self.mean.shape != self.std.shape:
            raise ValueError(
                f"mean and std must be equal-length vectors, got {tuple(self.mean.shape)}, {tuple(self.std.shape)}"
            )
        if not (torch.all(torch.isfinite(self.mean)) and torch.all(self.std > 0)):
            raise ValueError("statistics must be finite with a positive std")

    @property
    def dim(self) -> int:
        return int(self.mean.shape[0])

    @classmethod
    def from_features(cls, features: torch.Tensor, *, mask: torch.Tensor | None = None) -> MotionStats:
        """From (N, T, D) or (T, D) features; `mask` (N, T) selects the valid frames."""
        flat = features.reshape(-1, features.shape[-1]).double()
        if mask is not None:
            flat = flat[mask.reshape(-1).bool()]
        if flat.shape[0] < 2:
            raise ValueError("need at least two frames to estimate statistics")
        return cls(mean=flat.mean(0).float(), std=flat.std(0).clamp_min(MIN_STD).float())

    def normalize(self, features: torch.Tensor) -> torch.Tensor:
        return (features - self.mean.to(features)) / self.std.to(features)

    def denormalize(self, features: torch.Tensor) -> torch.Tensor:
        return features * self.std.to(features) + self.mean.to(features)

    def save(self, path: Path) -> None:
        with atomic_path(Path(path)) as temporary:
            save_file({"mean": self.mean.contiguous(), "std": self.std.contiguous()}, str(temporary))

    @classmethod
    def load(cls, path: Path) -> MotionStats:
        try:
            tensors = load_file(str(path))
        except (OSError, SafetensorError) as error:
            raise ValueError(f"{path}: not a statistics file ({error})") from error
        if set(tensors) != {"mean", "std"}:
            raise ValueError(f"{path}: expected tensors 'mean' and 'std', found {sorted(tensors)}")
        return cls(mean=tensors["mean"], std=tensors["std"])
