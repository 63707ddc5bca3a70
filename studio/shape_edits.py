"""A β slider being dragged: the mesh follows at once, a draft motion (few steps, same noise) at most every
`DRAFT_INTERVAL_S` while it moves, and the full motion once the edits pause.

The drafts and the debounce live here so that the session's generation code reads as one path; the full
result goes through the session's own `submit` like any other request.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from odoriko_core.body import Shape
from odoriko_core.motion import MotionClip
from odoriko_core.pipeline import Odoriko
from studio.lineup import BodyState, Lineup
from studio.panels.condition_panel import ConditionSpec
from studio.sampling import noise_for, sample
from studio.server.jobs import Debouncer, JobContext
from studio.stage.viewport import Viewport
from studio.tab import Tab

DEBOUNCE_S = 0.1
"""Quiet time after which an edit counts as released. viser sends no release event, so this wait is part of
every release's latency; a drag sends values far more often than this, and a pause mid-drag that starts a
full motion costs little, since the next value cancels it (`edit`)."""
GESTURE_GAP_S = 1.0
"""Edits of one body closer together than this are one gesture, which Undo takes back as a whole."""
DRAFT_STEPS = 4
"""Denoising steps of the draft shown while a slider is dragged. benchmarks/bench_generate.py's steps
table (docs/performance.md): one body of the shipped checkpoint takes 0.419 s at 5 steps, just over the
0.4 s a draft may take on these machines, and 0.173 s at 1; 4 fit."""
DRAFT_INTERVAL_S = 0.4

SubmitMotion = Callable[[ConditionSpec, list[BodyState], float], None]
"""The session's request for a body's full motion: condition, the body, and when its edit started."""


class ShapeEdits:
    """Edits of the selected body's shape, as they arrive from the sliders, presets and tools."""

    def __init__(
        self,
        tab: Tab,
        *,
        model: Odoriko,
        lineup: Lineup,
        viewport: Viewport,
        requested: Callable[[], ConditionSpec | None],
        submit_motion: SubmitMotion,
        retarget: Callable[[MotionClip, Shape, str], MotionClip],
        on_shape: Callable[[], None],
    ) -> None:
        self._tab = tab
        self._model = model
        self._lineup = lineup
        self._viewport = viewport
        self._requested = requested
        self._submit_motion = submit_motion
        self._retarget = retarget
        self._on_shape = on_shape
        self._edited = 0
        self._gesture: int | None = None
        """The row's `undo_version` once this gesture (a drag, a run of typed values) remembered the row
        before it; None when no gesture is open."""
        self._shape_before: Shape | None = None
        """The edited body's shape before the open gesture, for its name in the history."""
        self._edit_started = float("-inf")
        self._last_draft = 0.0
        self._debouncer = Debouncer(self._commit, delay_s=DEBOUNCE_S)
        self.latencies: list[float] = []
        """Seconds from the last edit of a body's shape to its regenerated motion being on screen."""

    def edit(self, shape: Shape) -> None:
        """A control changed the selected body: show it now, draft while it moves, regenerate once it stops."""
        with self._tab.lock:
            body = self._lineup.selected_body
            now = time.monotonic()
            gesture_goes_on = (
                self._gesture == self._lineup.undo_version
                and body.uid == self._edited
                and now - self._edit_started <= GESTURE_GAP_S
            )
            if not gesture_goes_on:
                self._lineup.remember("shape edit")  # Undo brings back the shape and motion from before it
                self._gesture = self._lineup.undo_version
                self._shape_before = body.shape
            self._lineup.rename_last(self._lineup.shape_change(body.uid, self._shape_before, shape))
            # A full motion queued or running for the shape before this edit would only hold up the drafts.
            superseded = self._tab.job_key("body", body.uid)
            self._tab.jobs.cancel(lambda key: key == superseded)
            body.shape = shape
            self._edited = body.uid
            self._edit_started = now
            self._on_shape()
            spec = self._requested()
            if not body.estimated and spec is not None and self._edit_started - self._last_draft >= DRAFT_INTERVAL_S:
                self._last_draft = self._edit_started
                self._submit_draft(spec, body)
        self._debouncer.trigger()

    def delivered(self, edit_started: float) -> str:
        """Record the latency of an edit whose full motion is now on screen; the status line to show."""
        self.latencies.append(time.monotonic() - edit_started)
        return f"regenerated {self.latencies[-1]:.1f} s after the edit"

    def cancel(self) -> None:
        """End the gesture and drop its pending regeneration: the row is being generated anew, or closed."""
        self._debouncer.cancel()
        self._gesture = None

    def _submit_draft(self, spec: ConditionSpec, body: BodyState) -> None:
        """The body's motion at `DRAFT_STEPS` steps from the same noise. It is shown only if no full job was
        submitted for the body after it (`version`), so a draft never replaces a newer full result."""
        version, shape, noise = body.version, body.shape, noise_for(spec, [body])
        steps = min(DRAFT_STEPS, spec.steps)

        def work(context: JobContext) -> MotionClip:  # progress: a released slider cancels it between steps
            return sample(self._model, spec, [shape], noise, steps=steps, progress=context.step)[0]

        def done(clip: MotionClip) -> None:
            with self._tab.lock:
                if body not in self._lineup.bodies or body.version != version:
                    return
                body.clip = clip if body.shape == shape else self._retarget(clip, body.shape, "first_frame")
                body.draft = True
                self._viewport.build(body)  # the mesh takes the dragged shape with its draft motion
                self._viewport.sync_timeline()
                self._tab.set_status(
                    f"Draft of body {self._lineup.index(body.uid) + 1} ({steps} steps) while the slider moves; "
                    f"release it for the full {spec.steps}-step motion."
                )

        self._tab.jobs.submit(
            self._tab.job_key("draft", body.uid), work, owner=self._tab.key, on_done=done, on_error=self._tab.report
        )

    def _commit(self) -> None:
        """The edits paused: the full motion is queued first (what the user waits for); meanwhile the old
        motion plays on the new body."""
        with self._tab.lock:
            body = self._lineup.find(self._edited)
            if body is None or self._gesture != self._lineup.undo_version:
                return  # the body went, or Undo (or another change Undo covers) came after the edit
            body.version += 1
            spec = self._requested()
            if not body.estimated and spec is not None:
                # A draft still queued or running would only delay the full motion: it is dropped.
                draft = self._tab.job_key("draft", body.uid)
                self._tab.jobs.cancel(lambda key: key == draft)
                self._submit_motion(spec, [body], self._edit_started)
                body.draft = body.clip is not None  # the old motion on the new body, until the new one comes
            if body.clip is not None:
                body.clip = self._retarget(body.clip, body.shape, "all_frames" if body.estimated else "first_frame")
            self._viewport.build(body)
            self._viewport.sync_timeline()
            if body.estimated:
                self._tab.set_status(
                    "The estimated motion now plays on the edited body. To generate for this body, choose text "
                    "or music and press **Generate**."
                )
