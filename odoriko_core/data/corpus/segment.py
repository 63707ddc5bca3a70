"""`Segment`: what every action generator returns — joint rotations plus the hints the root solver needs —
and the cross-fade that chains segments into one clip."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from odoriko_core.data.corpus.blend import slerp
from odoriko_core.data.corpus.curves import smoothstep


@dataclass
class Segment:
    """One action in the body's own heading frame; the root's world placement is solved later.

    `local[:, 0]` is the pelvis orientation relative to the heading frame, in SMPL rest coordinates;
    `local[:, 1:]` are SMPL's local joint rotations. `heading_rate[t]` turns the heading between frames
    t and t+1. During `flight` frames no foot supports the body: the pelvis follows a ballistic arc and
    `flight_velocity` (heading frame, m/frame; NaN keeps the take-off momentum) moves it horizontally.
    `contact` (left, right) says when each foot is meant to bear weight: the solver plants those feet
    (and only those) on the floor. `flat_feet` and `gaze` weight the foot-flattening and head-stabilising
    passes.
    """

    family: str
    local: np.ndarray  # (T, 22, 3, 3)
    heading_rate: np.ndarray  # (T,)
    flight: np.ndarray  # (T,) bool
    flight_velocity: np.ndarray  # (T, 2)
    contact: np.ndarray  # (T, 2) bool
    flat_feet: np.ndarray  # (T, 2)
    gaze: np.ndarray  # (T,)
    words: Mapping[str, str] = field(default_factory=dict)
    accents: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    @property
    def num_frames(self) -> int:
        return int(self.local.shape[0])

    def head(self, frames: int) -> Segment:
        """The first `frames` frames."""
        if not 0 < frames <= self.num_frames:
            raise ValueError(f"cannot keep {frames} of {self.num_frames} frames")
        return replace(
            self,
            local=self.local[:frames],
            heading_rate=self.heading_rate[:frames],
            flight=self.flight[:frames],
            flight_velocity=self.flight_velocity[:frames],
            contact=self.contact[:frames],
            flat_feet=self.flat_feet[:frames],
            gaze=self.gaze[:frames],
            accents=self.accents[self.accents < frames],
        )

    @classmethod
    def from_rotations(
        cls,
        family: str,
        local: np.ndarray,
        *,
        heading_rate: np.ndarray | None = None,
        flight: np.ndarray | None = None,
        flight_velocity: np.ndarray | None = None,
        contact: np.ndarray | None = None,
        flat_feet: np.ndarray | None = None,
        gaze: np.ndarray | float = 0.8,
        words: Mapping[str, str] | None = None,
        accents: Sequence[int] = (),
    ) -> Segment:
        frames = local.shape[0]
        flight = np.zeros(frames, dtype=bool) if flight is None else np.asarray(flight, dtype=bool)
        if contact is None:
            contact = np.repeat(~flight[:, None], 2, axis=1)
        return cls(
            family=family,
            local=local,
            heading_rate=np.zeros(frames) if heading_rate is None else np.asarray(heading_rate, dtype=np.float64),
            flight=flight,
            flight_velocity=np.full((frames, 2), np.nan) if flight_velocity is None else flight_velocity,
            contact=np.asarray(contact, dtype=bool) & ~flight[:, None],
            flat_feet=np.zeros((frames, 2)) if flat_feet is None else np.asarray(flat_feet, dtype=np.float64),
            gaze=np.broadcast_to(np.asarray(gaze, dtype=np.float64), (frames,)).copy(),
            words=dict(words or {}),
            accents=np.asarray(accents, dtype=np.int64),
        )


@dataclass(frozen=True)
class Timeline:
    """Segments chained into one: the combined segment and where each part starts and ends in it."""

    segment: Segment
    spans: tuple[tuple[int, int], ...]


def _ground_frames(flight: np.ndarray) -> int:
    """How many frames from the start of `flight` stay on the ground."""
    return int(np.argmax(flight)) if flight.any() else int(flight.shape[0])


def chain(segments: Sequence[Segment], overlaps: Sequence[int], *, frames: int | None = None) -> Timeline:
    """Cross-fade consecutive segments over `overlaps[i]` frames: slerp the joint rotations with an
    eased weight, blend the heading rate and the pass weights linearly.

    Flight never overlaps a seam: a cross-fade is shortened to the ground frames on both sides of it
    (a run may leave its last stance only a few frames long). The frames that shortening adds are cut
    from the end when `frames` fixes the total length."""
    if len(overlaps) != len(segments) - 1:
        raise ValueError("need one overlap per seam")
    if not segments:
        raise ValueError("need at least one segment")
    result = segments[0]
    spans = [(0, result.num_frames)]
    for nxt, overlap in zip(segments[1:], overlaps, strict=True):
        if not 0 < overlap < min(result.num_frames, nxt.num_frames):
            raise ValueError(f"overlap {overlap} does not fit segments of {result.num_frames}, {nxt.num_frames}")
        overlap = min(overlap, _ground_frames(result.flight[::-1]), _ground_frames(nxt.flight))
        if overlap < 1:
            raise ValueError("segments must start and end on the ground to be chained")
        start = result.num_frames - overlap
        weight = smoothstep((np.arange(overlap) + 1.0) / (overlap + 1.0))
        blended = slerp(result.local[start:], nxt.local[:overlap], weight[:, None])
        mix = weight[:, None]

        def joined(
            a: np.ndarray, b: np.ndarray, seam: np.ndarray, start: int = start, overlap: int = overlap
        ) -> np.ndarray:
            return np.concatenate((a[:start], seam, b[overlap:]), axis=0)

        result = Segment(
            family=result.family,
            local=joined(result.local, nxt.local, blended),
            heading_rate=joined(
                result.heading_rate,
                nxt.heading_rate,
                (1 - weight) * result.heading_rate[start:] + weight * nxt.heading_rate[:overlap],
            ),
            flight=joined(result.flight, nxt.flight, np.zeros(overlap, dtype=bool)),
            flight_velocity=joined(result.flight_velocity, nxt.flight_velocity, np.full((overlap, 2), np.nan)),
            contact=joined(result.contact, nxt.contact, result.contact[start:] | nxt.contact[:overlap]),
            flat_feet=joined(
                result.flat_feet, nxt.flat_feet, (1 - mix) * result.flat_feet[start:] + mix * nxt.flat_feet[:overlap]
            ),
            gaze=joined(result.gaze, nxt.gaze, (1 - weight) * result.gaze[start:] + weight * nxt.gaze[:overlap]),
            words=result.words,
            accents=np.concatenate((result.accents, nxt.accents + start)),
        )
        spans.append((start, result.num_frames))
    if frames is not None and result.num_frames > frames:
        result = result.head(frames)
        spans = [(begin, min(end, frames)) for begin, end in spans]
    return Timeline(segment=result, spans=tuple(spans))
