"""Single performances of one body, outside any clip plan: what the shape-rule table renders on the corpus
side (`odoriko_core.evaluation.shape_rules`) so two bodies can do the same thing on the same stream.

Each returns the solved motion (joint rotations and world joints); none adds a camera, captions or blends.
"""

from __future__ import annotations

import numpy as np

from odoriko_core.data.corpus.dance import dance
from odoriko_core.data.corpus.gait import GAITS, gait
from odoriko_core.data.corpus.idle import idle
from odoriko_core.data.corpus.jumps import jump
from odoriko_core.data.corpus.locomotion import locomotion
from odoriko_core.data.corpus.music import track
from odoriko_core.data.corpus.solve import SolvedMotion, solve
from odoriko_core.data.corpus.subject import Subject
from odoriko_core.motion import MOTION_FPS

FPS = MOTION_FPS
IN_PLACE_MOVES = ("sway", "step_touch", "bounce", "body_roll", "shimmy")  # no spin: it mixes the axes
DANCE_TRACK = "happy_acoustic_1"


def straight_gait(subject: Subject, *, family: str = "walk", frames: int = 200) -> SolvedMotion:
    """A straight gait (walk, jog or run) at normal manner: no random draw, so every body walks its own
    rule-given gait and nothing else differs."""
    return solve(gait(subject.style, GAITS[family], family=family, frames=frames, fps=FPS), subject.rig, fps=FPS)


def standing_jump(subject: Subject, *, frames: int = 60, seed: int = 7) -> SolvedMotion:
    return solve(
        jump(np.random.default_rng(seed), subject, frames=frames, fps=FPS, forward=False), subject.rig, fps=FPS
    )


def in_place_dance(subject: Subject, *, frames: int = 196, track_id: str = DANCE_TRACK, seed: int = 11) -> SolvedMotion:
    """A dance of in-place moves to a bundled track from its start, timed on the track's beats."""
    chosen = track(track_id)
    beats = chosen.dance_beats()
    period = float(np.median(np.diff(beats)))
    segment = dance(
        np.random.default_rng(seed),
        subject,
        frames=frames,
        fps=FPS,
        beats=beats[beats < frames],
        bpm=60 * FPS / period,
        moves=IN_PLACE_MOVES,
    )
    return solve(segment, subject.rig, fps=FPS)


def quiet_stand(subject: Subject, *, frames: int = 160, seed: int = 0) -> SolvedMotion:
    """The idle family's quiet stance (breathing and postural sway on planted feet)."""
    segment = idle(np.random.default_rng(seed), subject, frames=frames, fps=FPS, activity="stand")
    return solve(segment, subject.rig, fps=FPS)


def forward_walk(subject: Subject, seed: int, *, frames: int = 200) -> SolvedMotion | None:
    """The corpus's walk family on the random stream `seed` (manner, amplitude, cadence, leading foot), or
    None where that stream curves, circles or walks backwards. The draws come before the body is read, so
    one seed is one stream for every body."""
    segment = locomotion(np.random.default_rng(seed), subject, family="walk", frames=frames, fps=FPS)
    if segment.words.get("direction") != "forward":
        return None
    return solve(segment, subject.rig, fps=FPS)
