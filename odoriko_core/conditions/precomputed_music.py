"""Music features made ahead of time, for files known in advance: the bundled songs.

A process's first librosa analysis costs about ten seconds (librosa imports its submodules and loads
numba's kernels) before the ~1 s the analysis itself takes, and the studio's first bundled song waited
on it. `MusicEncoder` looks a file up here by the SHA-256 of its bytes first, so a known song costs a
hash, and an edited or unknown file is analysed as before (only a file of a stored size is hashed, so
an uploaded song costs one `stat`). An entry holds the whole file's features and
each frame's peak amplitude: a crop is cut from them exactly as from a fresh analysis, silence check
included. `odoriko_core.data.corpus.music.write_catalogue` writes the bundled songs' entries; a test
checks them against a fresh analysis.

File layout (safetensors): per entry `<sha256>.<field>` tensors (tokens, peaks, beat_frames,
beat_times_s, onset_frames) and, in the header's metadata, `<sha256>` → JSON of source, duration_s,
tempo_bpm and the file's size in bytes.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from odoriko_core.conditions.base import EncodedCondition
from odoriko_core.io import atomic_path
from odoriko_core.motion.clip import MOTION_FPS

BUNDLED = Path(__file__).resolve().parents[2] / "assets" / "audio" / "features.safetensors"
"""The bundled songs' entries."""
_ARRAYS = ("beat_frames", "beat_times_s", "onset_frames")
_SCALARS = ("source", "duration_s", "tempo_bpm")


def file_digest(path: str | os.PathLike[str]) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def frame_peaks(samples: np.ndarray, sample_rate: int, num_frames: int) -> np.ndarray:
    """(num_frames,) peak |amplitude| of mono samples within each 20 fps frame. The frame bounds are the
    ones a crop is cut at, so the peak over a crop's frames is the peak of the crop's samples."""
    bounds = np.round(np.arange(num_frames + 1) / MOTION_FPS * sample_rate).astype(np.int64)
    bounds = np.minimum(bounds, samples.shape[0])
    magnitude = np.abs(samples)
    return np.array(
        [magnitude[start:stop].max(initial=0.0) for start, stop in zip(bounds[:-1], bounds[1:], strict=True)],
        dtype=np.float32,
    )


@dataclass(frozen=True)
class StoredMusic:
    """One file's whole-length features and per-frame peaks."""

    encoded: EncodedCondition
    peaks: np.ndarray


@dataclass(frozen=True)
class PrecomputedMusic:
    entries: Mapping[str, StoredMusic]
    """By the SHA-256 of the file's bytes."""
    sizes: frozenset[int] = frozenset()
    """The stored files' sizes in bytes: a file of another size is not hashed."""

    @classmethod
    def read(cls, path: str | os.PathLike[str]) -> PrecomputedMusic:
        """The entries of a file written by `write`; a missing file is an empty store."""
        from safetensors import safe_open

        path = Path(path)
        if not path.is_file():
            return cls(entries={})
        entries, sizes = {}, set()
        with safe_open(str(path), framework="pt") as stored:
            for digest, scalars in (stored.metadata() or {}).items():
                fields = json.loads(scalars)
                sizes.add(int(fields["bytes"]))
                tokens = stored.get_tensor(f"{digest}.tokens")
                arrays = {name: stored.get_tensor(f"{digest}.{name}").numpy() for name in _ARRAYS}
                for array in arrays.values():
                    array.setflags(write=False)
                encoded = EncodedCondition(
                    modality="music",
                    tokens=tokens,
                    mask=torch.ones(tokens.shape[0], dtype=torch.bool),
                    global_feature=tokens.mean(dim=0),
                    frame_rate=MOTION_FPS,
                    extras={**{name: fields[name] for name in _SCALARS}, **arrays},
                )
                entries[digest] = StoredMusic(encoded=encoded, peaks=stored.get_tensor(f"{digest}.peaks").numpy())
        return cls(entries=entries, sizes=frozenset(sizes))

    def lookup(self, path: str | os.PathLike[str]) -> StoredMusic | None:
        if os.path.getsize(path) not in self.sizes:
            return None
        return self.entries.get(file_digest(path))


def write(stored: Mapping[Path, StoredMusic], out: Path) -> Path:
    """Write entries for the given files (keyed by their bytes' SHA-256), atomically."""
    from safetensors.torch import save_file

    tensors: dict[str, torch.Tensor] = {}
    metadata: dict[str, str] = {}
    for path, entry in sorted(stored.items()):
        digest = file_digest(path)
        extras = entry.encoded.extras
        tensors[f"{digest}.tokens"] = entry.encoded.tokens.contiguous()
        tensors[f"{digest}.peaks"] = torch.from_numpy(np.ascontiguousarray(entry.peaks, dtype=np.float32))
        for name in _ARRAYS:
            tensors[f"{digest}.{name}"] = torch.from_numpy(np.array(extras[name]))
        fields = {**{name: extras[name] for name in _SCALARS}, "bytes": Path(path).stat().st_size}
        metadata[digest] = json.dumps(fields, sort_keys=True)
    with atomic_path(out) as staging:
        save_file(tensors, str(staging), metadata=metadata)
    return out


@functools.lru_cache(maxsize=1)
def bundled() -> PrecomputedMusic:
    """The bundled songs' store, read once per process (about 0.7 MB)."""
    return PrecomputedMusic.read(BUNDLED)
