"""Turn dataset samples into the tensors training reads, once, before the first step.

Every sample's motion is encoded to the 136-d (generation) and 142-d (estimation) vectors, its captions
through the text encoder, its music through the music encoder (each track once) and its keypoints
through the keypoint encoder. Training then never touches a body model or an encoder.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import torch
from safetensors import safe_open
from safetensors.torch import save_file
from torch import Tensor

from odoriko_core.body import BodyModel
from odoriko_core.conditions.keypoints import KeypointEncoder
from odoriko_core.conditions.music import FEATURE_DIM, MusicEncoder
from odoriko_core.conditions.text import TextEncoder
from odoriko_core.data.sample import DatasetSample
from odoriko_core.model.inputs import Gender
from odoriko_core.motion import MotionStats, append_camera_root, encode

logger = logging.getLogger(__name__)

TASKS = ("t2m", "m2d", "v2m")


@dataclass(frozen=True)
class Partner:
    """A clip's performance on another body (`training.partners` finds and encodes them)."""

    motion: Tensor  # (T, 136) float32, raw, the same T as its clip's
    gender: int
    betas: Tensor  # (10,)


@dataclass
class PreparedSample:
    task: str
    motion: Tensor  # (T, 136) float32, raw (not normalised)
    estimation_motion: Tensor | None  # (T, 142) when keypoints and a camera exist
    gender: int
    betas: Tensor  # (10,)
    shape_known: bool
    caption_ids: list[int]  # indices into PreparedData.captions
    music_track: int | None  # index into PreparedData.music
    music_offset: int  # first music frame
    keypoints: Tensor | None  # (T, 54) normalised
    partner: Partner | None = None  # the same performance on another body (`training.partners`)


@dataclass
class PreparedData:
    samples: list[PreparedSample]
    captions: list[tuple[Tensor, Tensor]]  # (tokens (L, D) float16, global (G,))
    music: list[Tensor]  # (T, FEATURE_DIM) per track
    generation_stats: MotionStats
    estimation_stats: MotionStats
    music_stats: MotionStats

    def indices(self, task: str, *, partnered: bool = False) -> list[int]:
        """The samples of `task`; with `partnered`, only those that have a partner."""
        return [
            i
            for i, sample in enumerate(self.samples)
            if sample.task == task and (sample.partner is not None or not partnered)
        ]

    def estimation_indices(self) -> list[int]:
        return [i for i, sample in enumerate(self.samples) if sample.estimation_motion is not None]


def prepare(
    samples: Sequence[DatasetSample],
    *,
    text_encoder: TextEncoder,
    smpl_dir: Path | None = None,
    show_progress: bool = True,
) -> PreparedData:
    from tqdm.auto import tqdm

    bodies: dict[str, BodyModel] = {}
    # A dataset's sequences are not uploads: the 120 s bound on keypoints read from users does not apply.
    music_encoder, keypoint_encoder = MusicEncoder(), KeypointEncoder(max_duration_s=math.inf)
    caption_index: dict[str, int] = {}
    captions: list[tuple[Tensor, Tensor]] = []
    track_index: dict[Path, int] = {}
    music: list[Tensor] = []
    prepared: list[PreparedSample] = []

    for sample in tqdm(samples, desc="preparing", disable=not show_progress):
        shape = sample.clip.shape
        if shape.gender not in bodies:
            bodies[shape.gender] = BodyModel.load(shape.gender, smpl_dir=smpl_dir)
        motion, _ = encode(sample.clip, bodies[shape.gender])
        estimation_motion = keypoints = None
        if sample.keypoints_2d is not None and sample.camera_rotation is not None:
            estimation_motion = append_camera_root(motion, sample.clip, sample.camera_rotation).float()
            keypoints = keypoint_encoder.encode_array(sample.keypoints_2d).tokens
        ids = []
        for caption in sample.captions:
            if caption not in caption_index:
                encoded = text_encoder.encode(caption)
                caption_index[caption] = len(captions)
                captions.append((encoded.tokens.half(), encoded.global_feature.clone()))
            ids.append(caption_index[caption])
        track = None
        if sample.music_path is not None:
            path = Path(sample.music_path)
            if path not in track_index:
                track_index[path] = len(music)
                music.append(music_encoder.encode(path).tokens.clone())
            track = track_index[path]
        prepared.append(
            PreparedSample(
                task=sample.task,
                motion=motion.float(),
                estimation_motion=estimation_motion,
                gender=int(Gender.MALE if shape.gender == "male" else Gender.FEMALE),
                betas=torch.tensor(shape.betas, dtype=torch.float32),
                shape_known=sample.shape_known,
                caption_ids=ids,
                music_track=track,
                music_offset=int(round(sample.music_offset_s * 20.0)),
                keypoints=keypoints,
            )
        )
    if not prepared:
        raise ValueError("no training samples")
    generation_stats = MotionStats.from_features(torch.cat([s.motion for s in prepared]))
    estimation = [s.estimation_motion for s in prepared if s.estimation_motion is not None]
    estimation_stats = (
        MotionStats.from_features(torch.cat(estimation))
        if estimation
        else MotionStats(mean=torch.zeros(142), std=torch.ones(142))
    )
    music_stats = (
        MotionStats.from_features(torch.cat(music))
        if music
        else MotionStats(mean=torch.zeros(FEATURE_DIM), std=torch.ones(FEATURE_DIM))
    )
    counts = {task: sum(s.task == task for s in prepared) for task in TASKS}
    logger.info(
        "prepared %d samples %s, %d captions, %d music tracks", len(prepared), counts, len(captions), len(music)
    )
    return PreparedData(
        samples=prepared,
        captions=captions,
        music=music,
        generation_stats=generation_stats,
        estimation_stats=estimation_stats,
        music_stats=music_stats,
    )


def music_window(data: PreparedData, sample: PreparedSample, start: int, frames: int) -> Tensor:
    """The sample's music features for motion frames [start, start + frames), zero-padded past the track."""
    track = data.music[sample.music_track]
    first = sample.music_offset + start
    window = track[first : first + frames]
    if window.shape[0] < frames:
        window = torch.cat([window, torch.zeros(frames - window.shape[0], track.shape[1])])
    return window


def save_prepared(data: PreparedData, path: Path, *, key: str) -> None:
    """Write prepared tensors to one safetensors file (atomically), tagged with `key`: what they were
    prepared from (corpus manifest, text encoder, body). Preparing the corpus's training clips takes minutes
    of text encoding and kinematics (docs/training-notebook.md, run 11); a later run on the same data loads
    this instead."""
    tensors: dict[str, Tensor] = {}
    index: list[dict[str, object]] = []
    for i, sample in enumerate(data.samples):
        tensors[f"s{i}.motion"] = sample.motion
        tensors[f"s{i}.betas"] = sample.betas
        for name in ("estimation_motion", "keypoints"):
            value = getattr(sample, name)
            if value is not None:
                tensors[f"s{i}.{name}"] = value
        index.append(
            {
                "task": sample.task,
                "gender": sample.gender,
                "shape_known": sample.shape_known,
                "caption_ids": sample.caption_ids,
                "music_track": sample.music_track,
                "music_offset": sample.music_offset,
            }
        )
    for i, (tokens, sentence) in enumerate(data.captions):
        tensors[f"c{i}.tokens"], tensors[f"c{i}.global"] = tokens, sentence
    for i, track in enumerate(data.music):
        tensors[f"m{i}"] = track
    for name in ("generation_stats", "estimation_stats", "music_stats"):
        stats = getattr(data, name)
        tensors[f"{name}.mean"], tensors[f"{name}.std"] = stats.mean, stats.std
    metadata = {
        "key": key,
        "samples": json.dumps(index),
        "captions": str(len(data.captions)),
        "music": str(len(data.music)),
    }
    write_tensors(path, tensors, metadata=metadata)


def write_tensors(path: Path, tensors: dict[str, Tensor], *, metadata: dict[str, str]) -> None:
    """One safetensors file, written atomically: a cache that a killed run leaves whole or absent."""
    temporary = path.with_name(f".{path.name}.tmp")
    save_file({k: v.contiguous() for k, v in tensors.items()}, str(temporary), metadata=metadata)
    temporary.replace(path)


def read_tensors(path: Path, *, key: str) -> tuple[dict[str, Tensor], dict[str, str]] | None:
    """The tensors and metadata `write_tensors` wrote, or None when the file is absent or its metadata's
    `key` (what it was made from) is another."""
    if not path.is_file():
        return None
    with safe_open(str(path), framework="pt") as handle:
        metadata = handle.metadata() or {}
        if metadata.get("key") != key:
            return None
        tensors = {name: handle.get_tensor(name) for name in handle.keys()}  # noqa: SIM118 - safe_open API
    return tensors, metadata


def load_prepared(path: Path, *, key: str) -> PreparedData | None:
    """The data `save_prepared` wrote, or None when the file is absent or was prepared from other data."""
    stored = read_tensors(path, key=key)
    if stored is None:
        return None
    tensors, metadata = stored
    samples = [
        PreparedSample(
            task=entry["task"],
            motion=tensors[f"s{i}.motion"],
            estimation_motion=tensors.get(f"s{i}.estimation_motion"),
            gender=entry["gender"],
            betas=tensors[f"s{i}.betas"],
            shape_known=entry["shape_known"],
            caption_ids=list(entry["caption_ids"]),
            music_track=entry["music_track"],
            music_offset=entry["music_offset"],
            keypoints=tensors.get(f"s{i}.keypoints"),
        )
        for i, entry in enumerate(json.loads(metadata["samples"]))
    ]

    def stats(name: str) -> MotionStats:
        return MotionStats(mean=tensors[f"{name}.mean"], std=tensors[f"{name}.std"])

    return PreparedData(
        samples=samples,
        captions=[(tensors[f"c{i}.tokens"], tensors[f"c{i}.global"]) for i in range(int(metadata["captions"]))],
        music=[tensors[f"m{i}"] for i in range(int(metadata["music"]))],
        generation_stats=stats("generation_stats"),
        estimation_stats=stats("estimation_stats"),
        music_stats=stats("music_stats"),
    )
