"""Writing and reading a corpus: npz shards (no pickle) plus a JSON manifest.

Byte-identical by construction: clips are pure functions of (seed, index) and are written in index
order whatever the number of workers; shards are zip archives written entry by entry with a fixed
timestamp, fixed permissions and no compression (so not even the zlib version matters); the manifest is
sorted JSON without dates. Motion and keypoints are stored as float32.
"""

from __future__ import annotations

import hashlib
import io
import json
import multiprocessing
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from odoriko_core.body import Shape
from odoriko_core.body.files import resolve_body_file
from odoriko_core.data.corpus.camera import Camera
from odoriko_core.data.corpus.generate import GENERATOR_VERSION, generate_clip
from odoriko_core.data.corpus.music import catalogue
from odoriko_core.data.corpus.sample import TASKS, CorpusSample
from odoriko_core.io import atomic_path
from odoriko_core.motion import MotionClip

MANIFEST = "manifest.json"
# The demo checkpoint's corpus: ~4000 clips × ~6 s ≈ 500k frames, about 7 minutes to build on one core.
DEFAULT_SIZE = 4000
DEFAULT_SEED = 0
SHARD_SIZE = 256
FORMAT = "odoriko-corpus"
FORMAT_VERSION = 1
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)


@dataclass(frozen=True)
class CorpusManifest:
    """What a corpus directory holds: its recipe, provenance, shards and one entry per clip."""

    path: Path
    seed: int
    size: int
    shards: tuple[str, ...]
    clips: tuple[dict, ...]
    provenance: dict

    def split_indices(self, split: str) -> list[int]:
        return [clip["index"] for clip in self.clips if clip["split"] == split]

    @classmethod
    def load(cls, directory: Path) -> CorpusManifest:
        directory = Path(directory)
        document = json.loads((directory / MANIFEST).read_text())
        if document.get("format") != FORMAT or document.get("format_version") != FORMAT_VERSION:
            raise ValueError(f"{directory}: not an {FORMAT} v{FORMAT_VERSION} corpus")
        return cls(
            path=directory,
            seed=int(document["seed"]),
            size=int(document["size"]),
            shards=tuple(document["shards"]),
            clips=tuple(document["clips"]),
            provenance=document["provenance"],
        )


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _arrays(sample: CorpusSample) -> dict[str, np.ndarray]:
    clip = sample.clip
    camera = sample.camera
    return {
        "global_orient": clip.global_orient.astype(np.float32),
        "body_pose": clip.body_pose.astype(np.float32),
        "transl": clip.transl.astype(np.float32),
        "betas": clip.shape.betas_array(),
        "keypoints_2d": sample.keypoints_2d.astype(np.float32),
        "camera_rotation": camera.rotation.astype(np.float64),
        "camera_centres": camera.centres.astype(np.float32),
        "camera_intrinsics": np.array([camera.focal, *camera.principal], dtype=np.float64),
        "beat_frames": sample.beat_frames.astype(np.int64),
    }


def _entry(sample: CorpusSample, shard: str) -> dict:
    return {
        "index": sample.index,
        "shard": shard,
        "frames": sample.clip.num_frames,
        "gender": sample.clip.shape.gender,
        "betas": [round(b, 6) for b in sample.clip.shape.betas],
        "task": sample.task,
        "split": sample.split,
        "families": list(sample.families),
        "action_spans": [list(span) for span in sample.action_spans],
        "captions": list(sample.captions),
        "template_ids": list(sample.template_ids),
        "music_track": sample.music_track,
        "music_offset_s": sample.music_offset_s,
    }


def _write_shard(path: Path, samples: list[CorpusSample]) -> None:
    with atomic_path(path) as temporary, zipfile.ZipFile(temporary, "w", compression=zipfile.ZIP_STORED) as archive:
        for sample in samples:
            for name, array in _arrays(sample).items():
                buffer = io.BytesIO()
                np.lib.format.write_array(buffer, np.ascontiguousarray(array), allow_pickle=False)
                info = zipfile.ZipInfo(f"{sample.index:07d}/{name}.npy", date_time=_ZIP_TIME)
                info.external_attr = 0o644 << 16
                archive.writestr(info, buffer.getvalue())


def _provenance() -> dict:
    bodies = {gender: resolve_body_file(gender) for gender in ("female", "male")}
    return {
        "generator": GENERATOR_VERSION,
        "description": "procedural shape-aware motion (odoriko_core.data.corpus); no captured or licensed data",
        "body_model": {gender: {"file": path.name, "sha256": _sha256(path)} for gender, path in bodies.items()},
        "music": {
            track.track_id: {"file": track.path.name, "sha256": _sha256(track.path), "label_bpm": track.label_bpm}
            for track in catalogue()
        },
        "music_source": "immich-memories-music 0.1.0 (MIT); see assets/audio/PROVENANCE.md",
    }


def build_corpus(
    out_dir: Path, *, size: int, seed: int, workers: int = 1, body_stream: int | None = None
) -> CorpusManifest:
    """Generate clips 0..size-1 of corpus `seed` into `out_dir` (shards of 256 clips + manifest.json).

    With `body_stream`, the partner corpus: clip i is corpus `seed`'s clip i performed by another body,
    the pairs that paired-shape training compares."""
    if size < 1:
        raise ValueError(f"size must be positive, got {size}")
    if workers < 1:
        raise ValueError(f"workers must be positive, got {workers}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    shards: list[str] = []
    entries: list[dict] = []
    pending: list[CorpusSample] = []

    def flush() -> None:
        name = f"shard-{len(shards):05d}.npz"
        _write_shard(out_dir / name, pending)
        shards.append(name)
        entries.extend(_entry(sample, name) for sample in pending)
        pending.clear()

    def samples() -> Iterator[CorpusSample]:
        if workers == 1:
            yield from (generate_clip(index, seed=seed, body_stream=body_stream) for index in range(size))
            return
        with multiprocessing.Pool(workers) as pool:
            yield from pool.imap(_generate, [(index, seed, body_stream) for index in range(size)], chunksize=4)

    for sample in samples():
        pending.append(sample)
        if len(pending) == SHARD_SIZE:
            flush()
    if pending:
        flush()
    document = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "seed": seed,
        "size": size,
        **({} if body_stream is None else {"body_stream": body_stream}),
        "fps": 20.0,
        "shards": shards,
        "provenance": _provenance(),
        "splits": {split: sum(e["split"] == split for e in entries) for split in ("train", "heldout")},
        "tasks": {task: sum(e["task"] == task for e in entries) for task in TASKS},
        "clips": entries,
    }
    with atomic_path(out_dir / MANIFEST) as temporary:
        temporary.write_text(json.dumps(document, indent=1, sort_keys=True, ensure_ascii=False) + "\n")
    return CorpusManifest.load(out_dir)


def _generate(job: tuple[int, int, int | None]) -> CorpusSample:
    index, seed, body_stream = job
    return generate_clip(index, seed=seed, body_stream=body_stream)


def _sample(entry: dict, arrays: dict[str, np.ndarray]) -> CorpusSample:
    shape = Shape(gender=entry["gender"], betas=tuple(float(b) for b in arrays["betas"]))
    clip = MotionClip(
        global_orient=arrays["global_orient"],
        body_pose=arrays["body_pose"],
        transl=arrays["transl"],
        shape=shape,
        metadata={"source": GENERATOR_VERSION, "index": str(entry["index"]), "families": ",".join(entry["families"])},
    )
    intrinsics = arrays["camera_intrinsics"]
    camera = Camera(
        rotation=arrays["camera_rotation"],
        centres=arrays["camera_centres"].astype(np.float64),
        focal=float(intrinsics[0]),
        principal=(float(intrinsics[1]), float(intrinsics[2])),
    )
    return CorpusSample(
        index=int(entry["index"]),
        clip=clip,
        captions=tuple(entry["captions"]),
        template_ids=tuple(entry["template_ids"]),
        families=tuple(entry["families"]),
        action_spans=tuple((int(a), int(b)) for a, b in entry["action_spans"]),
        task=entry["task"],
        split=entry["split"],
        music_track=entry["music_track"],
        music_offset_s=float(entry["music_offset_s"]),
        beat_frames=arrays["beat_frames"],
        keypoints_2d=arrays["keypoints_2d"],
        camera=camera,
    )


def iter_corpus(directory: Path, *, split: str | None = None) -> Iterator[CorpusSample]:
    """Stream the samples of a corpus directory in index order, shard by shard (optionally one split)."""
    manifest = CorpusManifest.load(directory)
    by_shard: dict[str, list[dict]] = {}
    for entry in manifest.clips:
        if split is None or entry["split"] == split:
            by_shard.setdefault(entry["shard"], []).append(entry)
    for shard in manifest.shards:
        if shard not in by_shard:
            continue
        with np.load(manifest.path / shard, allow_pickle=False) as archive:
            for entry in by_shard[shard]:
                prefix = f"{entry['index']:07d}/"
                names = ("global_orient", "body_pose", "transl", "betas", "keypoints_2d", "camera_rotation")
                names += ("camera_centres", "camera_intrinsics", "beat_frames")
                yield _sample(entry, {name: archive[prefix + name] for name in names})


def load_corpus(directory: Path, *, split: str | None = None) -> list[CorpusSample]:
    """Every sample of a corpus directory (optionally only `split`), in index order."""
    return list(iter_corpus(directory, split=split))
