"""`generate_clip(index, seed=…)`: one corpus sample as a pure function of (seed, index).

Each clip draws its own random stream from `SeedSequence(seed, spawn_key=(index,))`, so clips can be
generated in any order, in parallel, and a corpus of a given seed and size is always the same. A clip
is a body (gender uniform, β ~ N(0, 1) truncated to ±2.5), a length of 40–196 frames, and either a
dance to a bundled track (m2d, 20 %) or a chain of one to three actions (t2m) cross-faded over
0.3–0.5 s; then captions, a camera and its 2D keypoints.

Idle clips (standing, weight shifts, looking around) take the place of 8 % of the text-to-motion clips,
chosen on a stream of their own, so every other clip is what it was before the family existed.

`body_stream` renders the same performance (actions, timing, music, captions, camera) on another body
drawn from that stream: the *partner* of a clip, which paired-shape training compares it with.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from odoriko_core.data.corpus import exercises, gestures, idle, jumps, locomotion
from odoriko_core.data.corpus.camera import detections, openpose_points, random_camera
from odoriko_core.data.corpus.captions import captions
from odoriko_core.data.corpus.dance import dance
from odoriko_core.data.corpus.music import catalogue
from odoriko_core.data.corpus.sample import CorpusSample
from odoriko_core.data.corpus.segment import Segment, chain
from odoriko_core.data.corpus.solve import solve
from odoriko_core.data.corpus.subject import Subject, make_subject, sample_shape
from odoriko_core.motion import MOTION_FPS, MotionClip

GENERATOR_VERSION = "odoriko-corpus-2"
MIN_FRAMES, MAX_FRAMES = 40, 196
HELDOUT_FRACTION = 0.1
DANCE_FRACTION = 0.2
IDLE_FRACTION = 0.08  # of text-to-motion clips
IDLE_STREAM = 3  # the random stream that picks idle clips and plans them

Generator = Callable[..., Segment]


@dataclass(frozen=True)
class Family:
    generate: Generator
    min_seconds: float
    weight: float  # relative frequency in text-to-motion plans (0: only in plans of its own, as idle)


def _gait(family: str) -> Generator:
    return lambda rng, subject, *, frames, fps: locomotion.locomotion(
        rng, subject, family=family, frames=frames, fps=fps
    )


FAMILIES: dict[str, Family] = {
    "walk": Family(_gait("walk"), 2.2, 3.0),
    "jog": Family(_gait("jog"), 2.0, 1.5),
    "run": Family(_gait("run"), 2.0, 1.5),
    "turn": Family(locomotion.turn, 2.2, 1.5),
    "side_step": Family(locomotion.side_step, 2.0, 1.0),
    "jump_in_place": Family(
        lambda rng, s, *, frames, fps: jumps.jump(rng, s, frames=frames, fps=fps, forward=False), 1.8, 1.0
    ),
    "jump_forward": Family(
        lambda rng, s, *, frames, fps: jumps.jump(rng, s, frames=frames, fps=fps, forward=True), 1.9, 1.0
    ),
    "hop": Family(jumps.hop, 2.0, 1.0),
    "squat": Family(exercises.squat, 2.2, 1.0),
    "lunge": Family(exercises.lunge, 3.4, 1.0),
    "stretch": Family(exercises.stretch, 2.6, 1.0),
    "sit_stand": Family(exercises.sit_stand, 3.8, 1.0),
    "wave": Family(gestures.wave, 2.0, 1.0),
    "clap": Family(gestures.clap, 2.0, 1.0),
    "punch": Family(gestures.punch, 2.0, 1.0),
    "kick": Family(gestures.kick, 2.4, 1.0),
    "idle": Family(idle.idle, 2.0, 0.0),  # last, with weight 0: the draws of the other plans are unchanged
}
ALL_FAMILIES: tuple[str, ...] = (*FAMILIES, "dance")


def clip_rng(seed: int, index: int, *, stream: int = 0) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index, stream)))


def _plan(rng: np.random.Generator, frames: int, fps: float) -> tuple[list[str], list[int], list[int]]:
    """Families, their frame counts and the cross-fades between them, fitting `frames` in total."""
    names = list(FAMILIES)
    weights = np.array([FAMILIES[n].weight for n in names])
    wanted = int(rng.choice([1, 2, 3], p=[0.5, 0.35, 0.15]))
    for count in range(wanted, 0, -1):
        chosen: list[str] = []
        for _ in range(count):
            allowed = weights * np.array([n not in chosen[-1:] for n in names])
            chosen.append(names[int(rng.choice(len(names), p=allowed / allowed.sum()))])
        overlaps = [int(round(rng.uniform(0.3, 0.5) * fps)) for _ in range(count - 1)]
        minimum = [int(np.ceil(FAMILIES[n].min_seconds * fps)) for n in chosen]
        spare = frames + sum(overlaps) - sum(minimum)
        if spare >= 0:
            shares = rng.dirichlet(np.ones(count)) * spare
            lengths = [m + int(s) for m, s in zip(minimum, shares, strict=True)]
            lengths[-1] += frames + sum(overlaps) - sum(lengths)
            return chosen, lengths, overlaps
    short = [n for n in names if FAMILIES[n].weight > 0 and FAMILIES[n].min_seconds * fps <= frames]
    name = short[int(rng.integers(len(short)))]
    return [name], [frames], []


def _idle_plan(rng: np.random.Generator, frames: int, fps: float) -> tuple[list[str], list[int], list[int]]:
    """Idle alone (60 %), or idle before or after one other action, when both fit their minimum lengths."""
    names = [n for n in FAMILIES if FAMILIES[n].weight > 0]
    weights = np.array([FAMILIES[n].weight for n in names])
    if rng.random() < 0.6:
        return ["idle"], [frames], []
    other = names[int(rng.choice(len(names), p=weights / weights.sum()))]
    chosen = ["idle", other] if rng.random() < 0.5 else [other, "idle"]
    overlap = int(round(rng.uniform(0.3, 0.5) * fps))
    minimum = [int(np.ceil(FAMILIES[n].min_seconds * fps)) for n in chosen]
    spare = frames + overlap - sum(minimum)
    if spare < 0:
        return ["idle"], [frames], []
    first = minimum[0] + int(rng.uniform(0.0, 1.0) * spare)
    return chosen, [first, frames + overlap - first], [overlap]


def _dance(rng: np.random.Generator, subject: Subject, frames: int, fps: float) -> tuple[Segment, str, int, np.ndarray]:
    tracks = catalogue()
    chosen = tracks[int(rng.integers(len(tracks)))]
    dance_beats = chosen.dance_beats()
    beats = np.zeros(0, dtype=np.int64)
    while len(beats) == 0:  # a window in a beatless stretch (an intro, a break) has nothing to dance to
        offset = int(rng.integers(0, chosen.frames - frames + 1))
        window = slice(offset, offset + frames)
        beats = dance_beats[(dance_beats >= window.start) & (dance_beats < window.stop)] - offset
    period = float(np.median(np.diff(dance_beats)))
    segment = dance(rng, subject, frames=frames, fps=fps, beats=beats, bpm=60.0 * fps / period)
    all_beats = chosen.beat_frames
    clip_beats = all_beats[(all_beats >= window.start) & (all_beats < window.stop)] - offset
    return segment, chosen.track_id, offset, clip_beats


def generate_clip(index: int, *, seed: int, body_stream: int | None = None) -> CorpusSample:
    """Corpus clip `index` of the corpus with `seed`; with `body_stream`, its performance on another body."""
    if index < 0:
        raise ValueError(f"index must be non-negative, got {index}")
    if body_stream is not None and body_stream <= IDLE_STREAM:
        raise ValueError(f"body_stream must be above {IDLE_STREAM} (the lower streams are the clip's own)")
    fps = MOTION_FPS
    rng = clip_rng(seed, index)
    split = "heldout" if rng.random() < HELDOUT_FRACTION else "train"
    shape = sample_shape(rng)  # drawn even for a partner, so the rest of the stream stays the clip's own
    if body_stream is not None:
        shape = sample_shape(clip_rng(seed, index, stream=body_stream))
    subject = make_subject(shape)
    frames = int(rng.integers(MIN_FRAMES, MAX_FRAMES + 1))
    track_id, offset, beats = None, 0, np.zeros(0, dtype=np.int64)
    spans: tuple[tuple[int, int], ...] = ((0, frames),)
    if rng.random() < DANCE_FRACTION:
        task = "m2d"
        segment, track_id, offset, beats = _dance(rng, subject, frames, fps)
        actions = [("dance", segment.words)]
    else:
        task = "t2m"
        idle_rng = clip_rng(seed, index, stream=IDLE_STREAM)
        if idle_rng.random() < IDLE_FRACTION:
            names, lengths, overlaps = _idle_plan(idle_rng, frames, fps)
        else:
            names, lengths, overlaps = _plan(rng, frames, fps)
        parts = [FAMILIES[n].generate(rng, subject, frames=f, fps=fps) for n, f in zip(names, lengths, strict=True)]
        timeline = chain(parts, overlaps, frames=frames)
        segment, spans = timeline.segment, timeline.spans
        actions = [(n, p.words) for n, p in zip(names, parts, strict=True)]
    solved = solve(segment, subject.rig, fps=fps)
    families = tuple(name for name, _ in actions)
    clip = MotionClip(
        global_orient=solved.global_orient,
        body_pose=solved.body_pose,
        transl=solved.transl,
        shape=shape,
        fps=fps,
        metadata={
            "source": GENERATOR_VERSION,
            "seed": str(seed),
            "index": str(index),
            "families": ",".join(families),
            **({} if body_stream is None else {"body_stream": str(body_stream)}),
        },
    )
    texts = captions(actions, split=split, rng=clip_rng(seed, index, stream=1))
    camera_rng = clip_rng(seed, index, stream=2)
    camera = random_camera(camera_rng, solved.pose.positions[:, 0], height=subject.anthropometry.height, fps=fps)
    keypoints = detections(camera_rng, camera, openpose_points(subject.rig, solved.pose))
    return CorpusSample(
        index=index,
        clip=clip,
        captions=tuple(c.text for c in texts),
        template_ids=tuple(c.template_id for c in texts),
        families=families,
        action_spans=spans,
        task=task,
        split=split,
        music_track=track_id,
        music_offset_s=offset / fps,
        beat_frames=beats,
        keypoints_2d=keypoints,
        camera=camera,
    )
