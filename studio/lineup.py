"""The bodies a tab compares side by side, as plain state: who they are, which one is selected, the
condition their motions were made under, the history Undo and Redo walk, and the words that name each
body. No GUI and no model here; the session shows what this holds and the viewport draws it.

Every request for new motion bumps a body's `version`; a result is shown only for bodies whose version it
was computed for, so a late result can never overwrite a newer edit.

The history is one list of named steps. Every change of the row is a step, a Generate included: an Undo
that skipped a Generate brought back motions made under another condition, under the new one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from odoriko_core.body import Shape
from odoriko_core.export.placement import body_label
from odoriko_core.motion import MotionClip
from studio.stage.scene import palette_color

if TYPE_CHECKING:
    from studio.panels.condition_panel import ConditionSpec

MAX_BODIES = 6
UNDO_DEPTH = 20


TAKES_KEPT = 6


@dataclass(frozen=True)
class Take:
    """One motion a body was shown with, to compare seeds and go back (the body's seed gallery)."""

    clip: MotionClip
    made_from: str
    seed: int | None
    """The condition's seed (None for an estimate)."""
    soundtrack: Path | None = None
    male_probability: float | None = None
    source_keypoints: np.ndarray | None = None

    def title(self, number: int, *, names: Sequence[str]) -> str:
        """ "take 2 · seed 3 · female · size +2.0 · a person walks": the shape too, since a body's takes
        of one prompt differ by seed and by the shape they were made on."""
        seed = "estimate" if self.seed is None else f"seed {self.seed}"
        return f"take {number} · {seed} · {self.clip.shape.summary(names=names)} · {self.made_from[:40]}"


@dataclass
class BodyState:
    """One compared body. `noise_seed` gives it its own noise when the noise is not locked."""

    uid: int
    shape: Shape
    color: tuple[int, int, int]
    noise_seed: int
    clip: MotionClip | None = None
    male_probability: float | None = None
    """ĝ, while the body's motion is the one estimated from a video or keypoints (None otherwise)."""
    version: int = 0
    made_from: str = ""
    """What the shown motion was made from (its prompt and song, or the upload it was estimated from):
    the body's own, for its export name, whatever the panel holds now."""
    soundtrack: Path | None = None
    """The song the shown motion dances to, for an MP4's soundtrack."""
    source_keypoints: np.ndarray | None = None
    """An estimated body's input keypoints (`EstimationResult.keypoints`), shown beside it."""
    takes: tuple[Take, ...] = ()
    """The last `TAKES_KEPT` motions shown, newest first (a tuple: Undo's copies never share it)."""
    draft: bool = False
    """The shown motion stands in until the body's full motion arrives (a few-step draft while a slider
    moves, or the motion from before the edit on the new shape): its label says so."""

    @property
    def estimated(self) -> bool:
        return self.male_probability is not None

    @property
    def input_note(self) -> str:
        """What the board behind an estimated body says about its input: how much of it showed a person."""
        if self.source_keypoints is None:
            return ""
        seen = float((self.source_keypoints[..., 2] > 0).any(axis=-1).mean())
        confidence = self.source_keypoints[..., 2][self.source_keypoints[..., 2] > 0]
        mean = float(confidence.mean()) if confidence.size else 0.0
        return f"input keypoints\nperson seen in {seen:.0%} of frames · mean confidence {mean:.2f}"

    def keep_take(self, seed: int | None) -> None:
        """Add the motion now shown to the body's takes."""
        if self.clip is not None:
            take = Take(self.clip, self.made_from, seed, self.soundtrack, self.male_probability, self.source_keypoints)
            self.takes = (take, *self.takes)[:TAKES_KEPT]

    def bring_back(self, take: Take) -> None:
        """Show an earlier take again, on the shape it was made for."""
        self.clip, self.shape, self.made_from = take.clip, take.clip.shape, take.made_from
        self.soundtrack, self.male_probability = take.soundtrack, take.male_probability
        self.source_keypoints = take.source_keypoints


@dataclass(frozen=True)
class RowState:
    """Everything a history step puts back: the bodies (motions, colours, takes), the selection, the
    sweep's axis, and the conditions the row was shown and requested under."""

    bodies: tuple[BodyState, ...]
    selected: int
    swept_beta: int | None
    condition: ConditionSpec | None
    requested: ConditionSpec | None


@dataclass(frozen=True)
class HistoryStep:
    """A named change of the row and the row on its far side: before it on the Undo list, after it on
    the Redo list."""

    name: str
    row: RowState


class Lineup:
    """The row of bodies. Callers hold the tab's lock around every use."""

    def __init__(self, first: Shape, *, beta_names: Sequence[str]) -> None:
        self.beta_names = tuple(beta_names)
        self.bodies: list[BodyState] = [BodyState(uid=0, shape=first, color=palette_color(0), noise_seed=0)]
        self.selected = 0
        self._next_uid = 1
        self.swept_beta: int | None = None
        """The β a sweep made this row along (its Measures plot's axis); None for any other row."""
        self.condition: ConditionSpec | None = None
        """The condition the shown motions were generated under; None before the first generation."""
        self.requested: ConditionSpec | None = None
        """The condition of the latest Generate or sweep, shown or still running: what edits generate under."""
        self._undo: list[HistoryStep] = []
        self._redo: list[HistoryStep] = []
        self.undo_version = 0
        """Moves on at every remember, undo and redo: a gesture that remembered the row at one version
        continues only while nothing else has touched the history since."""

    def __len__(self) -> int:
        return len(self.bodies)

    def body(self, uid: int) -> BodyState:
        return next(body for body in self.bodies if body.uid == uid)

    def find(self, uid: int) -> BodyState | None:
        return next((body for body in self.bodies if body.uid == uid), None)

    def index(self, uid: int) -> int:
        return next(index for index, body in enumerate(self.bodies) if body.uid == uid)

    @property
    def selected_body(self) -> BodyState:
        return self.body(self.selected)

    @property
    def num_frames(self) -> int:
        return max((body.clip.num_frames for body in self.bodies if body.clip is not None), default=1)

    def add(self, shape: Shape) -> BodyState:
        """A new body at the end of the row, in a colour no other body wears."""
        body = BodyState(
            uid=self._next_uid,
            shape=shape,
            noise_seed=self._next_uid,
            color=palette_color(self._next_uid, used=[b.color for b in self.bodies]),
        )
        self._next_uid += 1
        self.bodies.append(body)
        return body

    def remove(self, uid: int) -> None:
        self.bodies = [body for body in self.bodies if body.uid != uid]

    def replace_all(self, shapes: Sequence[Shape], *, swept_beta: int | None = None) -> None:
        """A new row of `shapes` (a sweep along `swept_beta`, or an opened project), the first selected."""
        self.swept_beta = swept_beta
        self.bodies = []
        for shape in shapes:
            self.add(shape)
        self.selected = self.bodies[0].uid

    def remember(self, name: str) -> None:
        """Keep the row as it is now, before the change `name` ("Generate: a person walks"), for Undo;
        what Redo held is gone, since the row now goes another way."""
        self._undo.append(HistoryStep(name, self._state()))
        del self._undo[:-UNDO_DEPTH]
        self._redo.clear()
        self.undo_version += 1

    def rename_last(self, name: str) -> None:
        """A change still going on (a drag) names its step by where it has got to."""
        if self._undo:
            self._undo[-1] = replace(self._undo[-1], name=name)

    @property
    def next_undo(self) -> str | None:
        return self._undo[-1].name if self._undo else None

    @property
    def next_redo(self) -> str | None:
        return self._redo[-1].name if self._redo else None

    def take_back(self) -> None:
        """Forget the last step and bring back its row as it was, versions included: the replacement it
        made way for never showed (an opened project that failed), so results still on their way for it
        land, and there is nothing to redo."""
        self._put(self._undo.pop().row)

    def undo(self) -> str | None:
        """Bring back the row before the last step; its name, or None when there is none."""
        return self._walk(self._undo, self._redo)

    def redo(self) -> str | None:
        """Bring back the row after the last undone step; its name, or None when there is none."""
        return self._walk(self._redo, self._undo)

    def _walk(self, source: list[HistoryStep], target: list[HistoryStep]) -> str | None:
        """Versions move on past every version the row or its history has held, so no result still on
        its way lands on a body brought back."""
        if not source:
            return None
        step = source.pop()
        target.append(HistoryStep(step.name, self._state()))  # the row as it is now: its versions too
        top = max(body.version for held in (*self._undo, *self._redo, step) for body in held.row.bodies)
        self._put(step.row)
        for offset, body in enumerate(self.bodies, start=1):
            body.version = top + offset
        self.undo_version += 1
        return step.name

    def _state(self) -> RowState:
        return RowState(
            bodies=tuple(replace(body) for body in self.bodies),
            selected=self.selected,
            swept_beta=self.swept_beta,
            condition=self.condition,
            requested=self.requested,
        )

    def _put(self, row: RowState) -> None:
        self.bodies = [replace(body) for body in row.bodies]
        self.selected, self.swept_beta = row.selected, row.swept_beta
        self.condition, self.requested = row.condition, row.requested

    def title(self, index: int, body: BodyState) -> str:
        """One line for the panel: "2 · female · size 1.5"."""
        summary = body.shape.summary(names=self.beta_names)
        if body.male_probability is not None:
            summary = f"estimated {summary} (p male {body.male_probability:.2f})"
        return f"{index + 1} · {summary}"

    def shape_change(self, uid: int, before: Shape, after: Shape) -> str:
        """A shape edit's name in the history: "β0 (size) of body 2: 0.0 → 1.5"."""
        where = f"body {self.index(uid) + 1}" if self.find(uid) is not None else "a body"
        if before.gender != after.gender:
            return f"gender of {where}: {before.gender} → {after.gender}"
        changed = [k for k, (a, b) in enumerate(zip(before.betas, after.betas, strict=True)) if a != b]
        if not changed:
            return f"shape of {where}"
        if len(changed) > 1:
            return f"{len(changed)} βs of {where}"
        k = changed[0]
        name = f" ({self.beta_names[k]})" if k < len(self.beta_names) else ""
        return f"β{k}{name} of {where}: {before.betas[k]:.1f} → {after.betas[k]:.1f}"

    def label(self, index: int, body: BodyState, *, in_scene: bool = True) -> str:
        """Two short lines over the body in the scene (and the MP4), narrow enough not to cover its
        neighbours; `in_scene` adds what only the live scene shows: the selection and a draft."""
        first, betas = body_label(index, body.shape, names=self.beta_names).split("\n")
        if body.male_probability is not None:
            first = f"{first}, estimated (p male {body.male_probability:.2f})"
        marker = "▶ " if in_scene and body.uid == self.selected else ""
        draft = " · draft" if in_scene and body.draft else ""
        return f"{marker}{first}{draft}\n{betas}"

    def origin(self, bodies: Sequence[BodyState]) -> str:
        """What `bodies` were made from, for an export name: their common origin, else "comparison"."""
        origins = {body.made_from for body in bodies}
        return origins.pop() if len(origins) == 1 else "comparison"
