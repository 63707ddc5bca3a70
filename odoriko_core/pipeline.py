"""`Odoriko`: the one entry point for generation and estimation, used by the CLI and the studio.

It is long because it is the facade: input checks at the boundary, windowing of long clips, decoding and
grounding, each short, each delegating to the package that owns the idea.

    model = Odoriko.from_pretrained()                # the shipped demo checkpoint
    clips = model.generate(text="a person jumps", shapes=[Shape("female"), Shape("male", betas=...)])
    result = model.estimate(keypoints="openpose_json_folder/")

Several bodies under one condition run as one batch. With `lock_noise` (the default) they share the
initial noise, so they differ only by shape. Requests longer than one 196-frame window are generated
window by window; each window after the first is conditioned on the overlap with its predecessor by
inpainting (the model's x̂0 is replaced by the known frames at every step), and the windows are joined
in feature space, where the root is stored as velocities, so the path continues without a seam. The
joined features then pass a Gaussian of σ = 0.75 frame that takes out the generator's jitter
(`smoothing`; 0 keeps the raw output).
"""

from __future__ import annotations

import functools
import logging
import os
import threading
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import Tensor

from odoriko_core import __version__
from odoriko_core.body import BodyModel, Shape
from odoriko_core.body.files import licence_note
from odoriko_core.checkpoint import (
    DEMO_CHECKPOINT,
    Checkpoint,
    CheckpointError,
    load_checkpoint,
    save_checkpoint,
    weights_digest,
)
from odoriko_core.checks import check_flag, check_integer, check_number, check_seed
from odoriko_core.conditions.base import EncodedCondition
from odoriko_core.conditions.keypoints import KeypointEncoder
from odoriko_core.conditions.music import MusicEncoder
from odoriko_core.conditions.precomputed_music import bundled as bundled_music
from odoriko_core.conditions.text import TextEncoder
from odoriko_core.diffusion.guidance import (
    ESTIMATION_GUIDANCE_SCALE,
    GENERATION_GUIDANCE_MIN_TIMESTEP,
    GENERATION_GUIDANCE_SCALE,
    GENERATION_SHAPE_GUIDANCE,
    GuidedDenoiser,
)
from odoriko_core.diffusion.samplers import SamplerName, sample
from odoriko_core.diffusion.schedule import NUM_TRAIN_TIMESTEPS
from odoriko_core.diffusion.windows import (
    SEAM_BLEND,
    Inpainted,
    estimation_window_starts,
    seam_weights,
    window_progress,
    window_starts,
)
from odoriko_core.model.config import OdorikoConfig
from odoriko_core.model.inputs import ConditionBatch, ShapeBatch
from odoriko_core.model.odoriko import OdorikoModel
from odoriko_core.model.outputs import DenoiserOutput
from odoriko_core.motion import (
    ESTIMATION_MOTION_DIM,
    MAX_WINDOW_FRAMES,
    MOTION_DIM,
    MOTION_FPS,
    MotionClip,
    MotionStats,
    check_fps,
    decode,
    ground,
)
from odoriko_core.motion.cleanup import clean_contacts
from odoriko_core.motion.contacts import CONTACT_SPEED
from odoriko_core.motion.smoothing import check_smoothing, smooth_features

logger = logging.getLogger(__name__)

MAX_BODIES = 8
MAX_FRAMES = int(60 * MOTION_FPS)
MAX_GUIDANCE = 20.0
"""Past this the guided prediction leaves anything the model was trained on (guidance 1e9 sent a root 49 m)."""
GENERATION_SMOOTHING = 0.75
"""σ (frames) of the default jitter filter on generated motion (`odoriko_core.motion.smoothing`): the σ at
which the demo generator's dances shake as much as the corpus's (docs/training-notebook.md)."""
ESTIMATION_CONTACT_SPEED = 0.02
"""m/frame: an estimated foot slower than this is planted and locked; a generated one below 0.05
(`motion.contacts.CONTACT_SPEED`). The keypoints already say where an estimated foot is, and locking every
foot under 5 cm/frame bent legs away from them: on 16 held-out corpus clips the root-relative MPJPE was
75.8 mm raw, 81.6 mm locked at 5 cm/frame and 76.7 mm at 2 cm/frame (the grounding alone changes nothing
root-relative; `benchmarks/probes/estimation_cleanup.py`)."""
ESTIMATION_SMOOTHING = 0.75
"""The same filter on estimated motion, which without it shakes 2.4× as hard as the corpus clip it came from
(16 held-out clips: 2.36 cm/frame² against 1.00; 0.81 with this filter)."""
ProgressCallback = Callable[[float], None]


@dataclass(frozen=True)
class EstimationResult:
    clip: MotionClip
    """The motion on the estimated body, in the canonical world frame."""
    shape: Shape
    male_probability: float
    """ĝ: the gender classifier's probability of male at the first denoising step (pure-noise motion input),
    averaged over the windows by length."""
    keypoints: np.ndarray | None = None
    """(T, 18, 3): the input as the estimator saw it, at the motion's frame rate: OpenPose-18 keypoints
    box-normalised (x right, y down, in [-0.5, 0.5]) with their confidence, (0, 0, 0) where unseen."""

    @property
    def seen_fraction(self) -> float:
        """The share of frames in which a person was seen: how much of the motion the input supports."""
        if self.keypoints is None:
            return 1.0
        return float((self.keypoints[..., 2] > 0).any(axis=-1).mean())


class Odoriko:
    """A loaded model with its statistics, encoders and body models. Thread-safe: calls are serialised."""

    def __init__(
        self, checkpoint: Checkpoint, *, smpl_dir: Path | str | None = None, text_encoder: TextEncoder | None = None
    ) -> None:
        self.config = checkpoint.config
        self.model = OdorikoModel(checkpoint.config)
        self.model.load_state_dict(checkpoint.state_dict, strict=True)
        self.model.eval()
        self.checkpoint = checkpoint
        self.smpl_dir = smpl_dir
        self._text_encoder = text_encoder
        self.music_encoder = MusicEncoder(precomputed=bundled_music())
        self.keypoint_encoder = KeypointEncoder()
        self._bodies: dict[str, BodyModel] = {}
        self._lock = threading.RLock()
        """Serialises calls across threads. Re-entrant, so that a caller's progress callback may itself
        call the model on the same thread (the studio runs another tab's short job between the denoising
        steps of a long one); the model holds no state between steps."""
        self._loading = threading.Lock()
        """Held while a lazily loaded part (the text encoder, a body) is made: two threads asking at once
        (the studio's warm-up and a caller) would each build one, and transformers' lazy imports are not
        safe to run from two threads at once."""
        self.body_model_id = self.body("neutral").body_model_id
        if checkpoint.body_model_id != self.body_model_id:
            warnings.warn(
                f"the checkpoint's β refer to body model {checkpoint.body_model_id!r}, but {self.body_model_id!r} "
                "is loaded: the same β give other bodies, so shape effects will not match training",
                stacklevel=2,
            )

    # ----------------------------------------------------------------------------------------- loading
    @functools.cached_property
    def provenance(self) -> dict[str, str]:
        """Recorded with every motion, written by every export: weights' digest (on first use), software, licence."""
        untrained = self.checkpoint.metadata.get("untrained")
        return {
            "checkpoint": "untrained" if untrained else weights_digest(self.checkpoint),
            "software": f"odoriko-studio {__version__}",
            "body_licence": licence_note(self.body_model_id),
        }

    @classmethod
    def from_pretrained(cls, path: Path | str | None = None, *, smpl_dir: Path | str | None = None) -> Odoriko:
        """Load a checkpoint directory; None loads the demo checkpoint shipped in assets/checkpoints/demo."""
        directory = Path(path) if path is not None else DEMO_CHECKPOINT
        if path is None and not (directory / "config.json").is_file():
            raise CheckpointError(
                f"the demo checkpoint is not in {directory}; train one with `odoriko train` or pass a path"
            )
        return cls(load_checkpoint(directory), smpl_dir=smpl_dir)

    @classmethod
    def untrained(
        cls, config: OdorikoConfig | None = None, *, seed: int = 0, smpl_dir: Path | str | None = None
    ) -> Odoriko:
        """Randomly initialised weights and identity statistics: for tests and for building the studio."""
        torch.manual_seed(seed)
        config = config or OdorikoConfig.demo()
        model = OdorikoModel(config)

        def identity(dim: int) -> MotionStats:
            return MotionStats(mean=torch.zeros(dim), std=torch.ones(dim))

        body_model_id = BodyModel.load("neutral", smpl_dir=smpl_dir).body_model_id
        checkpoint = Checkpoint(
            config=config,
            state_dict=model.state_dict(),
            generation_stats=identity(config.generator.motion_dim),
            estimation_stats=identity(config.estimator.motion_dim),
            music_stats=identity(config.generator.music_dim),
            body_model_id=body_model_id,
            metadata={"untrained": True},
        )
        return cls(checkpoint, smpl_dir=smpl_dir)

    def save_pretrained(self, directory: Path | str) -> None:
        save_checkpoint(
            Checkpoint(
                config=self.config,
                state_dict=self.model.state_dict(),
                generation_stats=self.checkpoint.generation_stats,
                estimation_stats=self.checkpoint.estimation_stats,
                music_stats=self.checkpoint.music_stats,
                body_model_id=self.checkpoint.body_model_id,
                metadata=self.checkpoint.metadata,
            ),
            Path(directory),
        )

    @property
    def text_encoder(self) -> TextEncoder:
        with self._loading:
            if self._text_encoder is None:  # loading MiniLM costs a second; music-only use never pays it
                self._text_encoder = TextEncoder(max_tokens=self.config.generator.max_text_tokens)
            return self._text_encoder

    @property
    def estimation_window(self) -> int:
        """Frames per estimation window: the longest window the estimator was trained on, as recorded in
        the checkpoint (the demo run trains on 16–64 frames); longer windows are attention lengths it
        never saw. A checkpoint without that record uses the generator's 196."""
        train_config = self.checkpoint.metadata.get("train_config", {})
        return int(min(train_config.get("estimation_max_frames", MAX_WINDOW_FRAMES), MAX_WINDOW_FRAMES))

    def body(self, gender: str) -> BodyModel:
        with self._loading:
            if gender not in self._bodies:
                self._bodies[gender] = BodyModel.load(gender, smpl_dir=self.smpl_dir)
            return self._bodies[gender]

    # -------------------------------------------------------------------------------------- conditions
    def encode_music(
        self, music: str | os.PathLike[str] | EncodedCondition, *, offset_s: float = 0.0
    ) -> EncodedCondition:
        if isinstance(music, EncodedCondition):
            return music
        return self.music_encoder.encode(music, offset_s=offset_s)

    def condition_batch(self, *, text: EncodedCondition | None, music: Tensor | None, batch: int) -> ConditionBatch:
        """One condition repeated `batch` times, as the generator reads it: music (T, 37) raw features are
        normalised with the checkpoint's statistics. Public for probes that call the generator directly."""
        text_tokens = text_mask = text_global = None
        if text is not None:
            text_tokens = text.tokens[None].expand(batch, -1, -1)
            text_mask = text.mask[None].expand(batch, -1)
            text_global = text.global_feature[None].expand(batch, -1)
        music_batch = None
        if music is not None:
            music_batch = self.checkpoint.music_stats.normalize(music)[None].expand(batch, -1, -1)
        return ConditionBatch.create(
            batch_size=batch, text_tokens=text_tokens, text_mask=text_mask, text_global=text_global, music=music_batch
        )

    # -------------------------------------------------------------------------------------- generation
    def generate(
        self,
        *,
        text: str | None = None,
        music: str | os.PathLike[str] | EncodedCondition | None = None,
        shapes: Sequence[Shape] = (Shape(),),
        num_frames: int | None = None,
        steps: int = 25,
        guidance: float = GENERATION_GUIDANCE_SCALE,
        guidance_min_timestep: int = GENERATION_GUIDANCE_MIN_TIMESTEP,
        shape_guidance: bool = GENERATION_SHAPE_GUIDANCE,
        sampler: SamplerName = "unipc",
        seed: int = 0,
        noise: Tensor | None = None,
        lock_noise: bool = True,
        music_offset_s: float = 0.0,
        smoothing: float = GENERATION_SMOOTHING,
        raw: bool = False,
        progress: ProgressCallback | None = None,
    ) -> list[MotionClip]:
        """One clip per shape, all under the same condition (text, music or both). `smoothing` is the σ in
        frames of the Gaussian that takes the generator's frame-to-frame jitter out (0: the raw output).
        Each clip is then put on its feet (`motion.cleanup.clean_contacts`) and long requests cross-fade
        their windows; `raw=True` skips both and keeps the network's motion, on one constant floor offset.
        `guidance_min_timestep` limits guidance to the noisier timesteps, and `shape_guidance` makes it
        sharpen the body's effect on the motion too (`GuidedDenoiser`)."""
        if text is None and music is None:
            raise ValueError("give a text prompt, music, or both")
        shapes = list(shapes)
        if not 1 <= len(shapes) <= MAX_BODIES or not all(isinstance(shape, Shape) for shape in shapes):
            raise ValueError(f"shapes must be 1 to {MAX_BODIES} Shape objects")
        steps = check_integer("steps", steps, 1, MAX_FRAMES)
        seed = check_seed("seed", seed)
        if num_frames is not None:
            num_frames = check_integer("num_frames", num_frames, 2, MAX_FRAMES)
        guidance = check_number("guidance", guidance, 0, MAX_GUIDANCE)
        guidance_min_timestep = check_integer("guidance_min_timestep", guidance_min_timestep, 0, NUM_TRAIN_TIMESTEPS)
        shape_guidance = check_flag("shape_guidance", shape_guidance)
        lock_noise = check_flag("lock_noise", lock_noise)
        smoothing = check_smoothing(smoothing)
        raw = check_flag("raw", raw)
        encoded_text = self.text_encoder.encode(text) if text is not None else None
        encoded_music = self.encode_music(music, offset_s=music_offset_s) if music is not None else None
        if num_frames is None:
            num_frames = min(encoded_music.length, MAX_WINDOW_FRAMES) if encoded_music is not None else 120
        if not 2 <= num_frames <= MAX_FRAMES:
            raise ValueError(
                f"num_frames must be in [2, {MAX_FRAMES}] ({MAX_FRAMES / MOTION_FPS:.0f} s), got {num_frames}"
            )
        if encoded_music is not None and encoded_music.length < num_frames:
            raise ValueError(
                f"the music lasts {encoded_music.length / MOTION_FPS:.1f} s, shorter than the "
                f"{num_frames / MOTION_FPS:.1f} s requested"
            )
        batch = len(shapes)
        if noise is not None:
            noise = torch.as_tensor(noise, dtype=torch.float32)
            if noise.shape[1:] != (num_frames, MOTION_DIM) or noise.shape[0] not in (1, batch):
                raise ValueError(f"noise must be (1 or {batch}, {num_frames}, {MOTION_DIM}), got {tuple(noise.shape)}")
        else:
            generator = torch.Generator().manual_seed(seed)
            noise = torch.randn(1 if lock_noise else batch, num_frames, MOTION_DIM, generator=generator)

        with self._lock:
            features = self._generate_windows(
                text=encoded_text,
                music=encoded_music.tokens if encoded_music is not None else None,
                shape=ShapeBatch.from_shapes(shapes),
                noise=noise.expand(batch, -1, -1),
                steps=steps,
                guidance=guidance,
                guidance_min_timestep=guidance_min_timestep,
                shape_guidance=shape_guidance,
                sampler=sampler,
                seam_blend=0 if raw else SEAM_BLEND,
                progress=progress,
            )
        features = smooth_features(features, sigma=smoothing)
        metadata = {
            "prompt": text or "",
            "music": "" if encoded_music is None else str(encoded_music.extras.get("source", "")),
            "music_offset_s": "" if encoded_music is None else f"{music_offset_s:g}",
            "seed": str(seed),
            "sampler": sampler,
            "steps": str(steps),
            "guidance": f"{guidance:g}",
            "guidance_min_timestep": str(guidance_min_timestep),
            "shape_guidance": str(shape_guidance).lower(),
            "smoothing": f"{smoothing:g}",
            "cleanup": "raw" if raw else "contacts",
            "body_model": self.body_model_id,
            **self.provenance,
        }
        return [
            self._decode(features[index], shape, metadata, raw=raw, contact_speed=CONTACT_SPEED)
            for index, shape in enumerate(shapes)
        ]

    def _generate_windows(
        self,
        *,
        text: EncodedCondition | None,
        music: Tensor | None,
        shape: ShapeBatch,
        noise: Tensor,
        steps: int,
        guidance: float,
        guidance_min_timestep: int,
        shape_guidance: bool,
        sampler: SamplerName,
        seam_blend: int,
        progress: ProgressCallback | None,
    ) -> Tensor:
        batch, num_frames, _ = noise.shape
        output = torch.zeros(batch, num_frames, MOTION_DIM)
        starts = window_starts(num_frames)
        for number, start in enumerate(starts):
            stop = min(start + MAX_WINDOW_FRAMES, num_frames)
            frames = stop - start
            conditions = self.condition_batch(
                text=text, music=None if music is None else music[start:stop], batch=batch
            )
            denoiser: Callable[[Tensor, Tensor], DenoiserOutput] = GuidedDenoiser(
                self.model.generator,
                conditions=conditions,
                shape=shape,
                frame_mask=torch.ones(batch, frames, dtype=torch.bool),
                scale=guidance,
                min_timestep=guidance_min_timestep,
                guide_shape=shape_guidance,
            )
            if number > 0:
                known = output[:, start : starts[number - 1] + MAX_WINDOW_FRAMES]
                denoiser = Inpainted(denoiser, known, seam_weights(known.shape[1], blend=seam_blend))
            result = sample(
                denoiser,
                (batch, frames, MOTION_DIM),
                steps=steps,
                sampler=sampler,
                noise=noise[:, start:stop],
                on_step=window_progress(progress, number, len(starts)),
            )
            output[:, start:stop] = result.x0
        return self.checkpoint.generation_stats.denormalize(output)

    def _decode(
        self, features: Tensor, shape: Shape, metadata: dict[str, str], *, raw: bool, contact_speed: float
    ) -> MotionClip:
        body = self.body(shape.gender)
        clip = decode(features.double(), shape=shape, body=body, metadata=metadata)
        return ground(clip, body, over="all_frames") if raw else clean_contacts(clip, body, contact_speed=contact_speed)

    # -------------------------------------------------------------------------------------- estimation
    def estimate(
        self,
        *,
        keypoints: str | os.PathLike[str] | np.ndarray | None = None,
        video: str | os.PathLike[str] | None = None,
        source_fps: float | None = None,
        steps: int = 25,
        sampler: SamplerName = "unipc",
        seed: int = 0,
        smoothing: float = ESTIMATION_SMOOTHING,
        raw: bool = False,
        progress: ProgressCallback | None = None,
    ) -> EstimationResult:
        """Motion and body shape (ĝ, β̂) from OpenPose-18 keypoints or a video; `smoothing` and `raw` as in
        `generate`."""
        steps = check_integer("steps", steps, 1, MAX_FRAMES)
        seed = check_seed("seed", seed)
        if source_fps is not None:
            source_fps = check_fps("source_fps", source_fps)
        smoothing = check_smoothing(smoothing)
        raw = check_flag("raw", raw)
        if (keypoints is None) == (video is None):
            raise ValueError("give exactly one of keypoints or video")
        if isinstance(keypoints, np.ndarray) and keypoints.dtype.kind not in "iuf":
            raise ValueError(f"keypoints must be a real-valued array, got {keypoints.dtype}")
        if video is not None:
            from odoriko_core.conditions.video import VideoEncoder

            encoded = VideoEncoder().encode(video)
        else:
            encoded = self.keypoint_encoder.encode(keypoints, source_fps=source_fps)
        num_frames = encoded.length
        if num_frames < 2:
            raise ValueError("estimation needs at least 2 frames of keypoints")
        generator = torch.Generator().manual_seed(seed)
        noise = torch.randn(1, num_frames, ESTIMATION_MOTION_DIM, generator=generator)
        output = torch.zeros(1, num_frames, ESTIMATION_MOTION_DIM)
        male_probability, betas, weight = 0.0, torch.zeros(10), 0
        window = self.estimation_window
        starts = estimation_window_starts(num_frames, window=window)
        with self._lock:
            for number, start in enumerate(starts):
                stop = min(start + window, num_frames)
                conditions = ConditionBatch.create(keypoints=encoded.tokens[None, start:stop])
                denoiser: Callable[[Tensor, Tensor], DenoiserOutput] = GuidedDenoiser(
                    self.model.estimator,
                    conditions=conditions,
                    shape=ShapeBatch.estimate(1),
                    frame_mask=torch.ones(1, stop - start, dtype=torch.bool),
                    scale=ESTIMATION_GUIDANCE_SCALE,
                )
                if number > 0:
                    known = output[:, start : starts[number - 1] + window]
                    denoiser = Inpainted(denoiser, known, torch.ones(known.shape[1]))
                result = sample(
                    denoiser,
                    (1, stop - start, ESTIMATION_MOTION_DIM),
                    steps=steps,
                    sampler=sampler,
                    noise=noise[:, start:stop],
                    on_step=window_progress(progress, number, len(starts)),
                )
                output[:, start:stop] = result.x0
                male_probability += float(result.male_prob[0]) * (stop - start)
                betas += result.betas[0] * (stop - start)
                weight += stop - start
        male_probability /= weight
        shape = Shape(gender="male" if male_probability >= 0.5 else "female", betas=(betas / weight).tolist())
        features = smooth_features(self.checkpoint.estimation_stats.denormalize(output[0]), sigma=smoothing)
        metadata = {
            "estimated_from": str(encoded.extras.get("source", "keypoints")),
            "seed": str(seed),
            "smoothing": f"{smoothing:g}",
            "male_probability": f"{male_probability:.3f}",
            "cleanup": "raw" if raw else "contacts",
            "body_model": self.body_model_id,
            **self.provenance,
        }
        return EstimationResult(
            clip=self._decode(features, shape, metadata, raw=raw, contact_speed=ESTIMATION_CONTACT_SPEED),
            shape=shape,
            male_probability=male_probability,
            keypoints=encoded.tokens.numpy().reshape(num_frames, -1, 3).copy(),
        )
