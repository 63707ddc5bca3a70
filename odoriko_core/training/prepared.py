"""Turn dataset samples into the tensors training reads, once, before the first step.

Every sample's motion is encoded to the 136-d (generation) and 142-d (estimation) vectors, its captions
through the text encoder, its music through the music encoder (each track once) and its keypoints
through the keypoint encoder. Training then never touches a body model or an encoder.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import torch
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


@dataclass
class PreparedData:
    samples: list[PreparedSample]
    captions: list[tuple[Tensor, Tensor]]  # (tokens (L, D) float16, global (G,))
    music: list[Tensor]  # (T, FEATURE_DIM) per track
    generation_stats: MotionStats
    estimation_stats: MotionStats
    music_stats: MotionStats

    def indices(self, task: str) -> list[int]:
        return [i for i, sample in enumerate(self.samples) if sample.task == task]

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
    music_encoder, keypoint_encoder = MusicEncoder(), KeypointEncoder()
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
