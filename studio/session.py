"""One browser tab's studio: its bodies, condition and playback, and the jobs it sends to the shared model.

State lives here and nowhere else; the panels only show it and report edits. Three kinds of thread touch
it (viser's callback pool, the job worker, the playback clock), so every change happens under one lock.
Every request for new motion bumps the bodies' `version`; a result is shown only for bodies whose version
it was computed for, so a late result can never overwrite a newer edit.
"""

from __future__ import annotations

import logging
import shutil
import threading
import time
import zipfile
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TypeVar

import numpy as np
import torch
import viser

from odoriko_core.body import BodyModel, Shape
from odoriko_core.conditions.base import ConditionInputError
from odoriko_core.conditions.video import MISSING_DETECTOR_MESSAGE, video_estimation_available
from odoriko_core.export import ExportedFile
from odoriko_core.motion import MOTION_DIM, MotionClip, ground
from odoriko_core.pipeline import EstimationResult, Odoriko
from odoriko_core.rotations import SMPL_REST_TO_WORLD, matrix_to_axis_angle
from studio.audio import UNAVAILABLE_NOTE, MusicPlayer, TrackLibrary, read_samples
from studio.bodies_panel import BodiesPanel, BodyRow
from studio.condition_panel import (
    KEYPOINT_SUFFIXES,
    MAX_SECONDS,
    VIDEO_SUFFIXES,
    ConditionPanel,
    ConditionSpec,
    Mode,
    MusicTrack,
)
from studio.export_panel import ExportPanel, build_export
from studio.jobs import Debouncer, JobContext, JobQueue
from studio.markup import literal
from studio.measures import measure, measures_table
from studio.playback import Clock, PlaybackPanel
from studio.scene import BodyRig, add_stage, frame_camera, lane_offsets, palette_color
from studio.uploads import save_upload, unpack_openpose

logger = logging.getLogger(__name__)
T = TypeVar("T")

MAX_BODIES = 6
DEBOUNCE_S = 0.25
DRAFT_STEPS = 4
"""Denoising steps of the draft shown while a slider is dragged. benchmarks/bench_generate.py's steps
table (docs/performance.md): one body of the shipped checkpoint takes 0.419 s at 5 steps, just over the
0.4 s a draft may take on these machines, and 0.173 s at 1; 4 fit."""
DRAFT_INTERVAL_S = 0.4
UNDO_DEPTH = 20
MODE_HINTS: dict[str, str] = {
    "text": "Type a prompt (or pick an example) and press **Generate**.",
    "music": "Choose a demo track or upload a song, then press **Generate**.",
    "text + music": "Type a prompt and choose a song: the motion follows both.",
    "video / keypoints": "Upload a video or keypoints and press **Estimate**: the estimated body joins the row.",
}
UNTRAINED_BANNER = "⚠️ **untrained model — motions are noise until the demo checkpoint ships**"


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

    @property
    def estimated(self) -> bool:
        return self.male_probability is not None


def standing_clip(body: BodyModel, shape: Shape) -> MotionClip:
    """One frame of the rest pose upright on the floor: what a body shows before it has motion."""
    orient = matrix_to_axis_angle(torch.tensor(SMPL_REST_TO_WORLD, dtype=torch.float64)).numpy()[None]
    clip = MotionClip(global_orient=orient, body_pose=np.zeros((1, 21, 3)), transl=np.zeros((1, 3)), shape=shape)
    return ground(clip, body, over="first_frame")


def noise_for(spec: ConditionSpec, bodies: Sequence[BodyState]) -> torch.Tensor:
    """The initial noise: one shared row when locked (what `generate` draws from the seed), else a row per
    body from its own seed, so regenerating one body alone reproduces its motion in the batch."""
    def row(seed: int) -> torch.Tensor:
        return torch.randn(1, spec.num_frames, MOTION_DIM, generator=torch.Generator().manual_seed(seed))

    if spec.lock_noise:
        return row(spec.seed)
    return torch.cat([row(spec.seed + 1 + body.noise_seed) for body in bodies])


class Session:
    """The studio of one browser tab."""

    def __init__(self, client: viser.ClientHandle, *, model: Odoriko, jobs: JobQueue, untrained: bool,
                 workdir: Path, tracks: TrackLibrary | None = None) -> None:
        self.client = client
        self.tracks = tracks or TrackLibrary()
        self.model = model
        self.jobs = jobs
        self.workdir = workdir
        self._lock = threading.RLock()
        self.beta_names: tuple[str, ...] = tuple(model.body("neutral").data.beta_names)
        self.bodies: list[BodyState] = [BodyState(uid=0, shape=Shape("female"), color=palette_color(0),
                                                  noise_seed=0)]
        self.selected = 0
        self._next_uid = 1
        self.condition: ConditionSpec | None = None
        """The condition the shown motions were generated under; None before the first generation."""
        self._requested: ConditionSpec | None = None
        """The condition of the latest Generate or sweep, shown or still running: what edits generate under."""
        self._rigs: list[BodyRig] = []
        """One per place in the row, in body order; places beyond the bodies are hidden."""
        self._music_samples: dict[Path, np.ndarray] = {}
        self._loaded_audio: Path | None = None
        self._pending = 0
        self._closed = False
        self._edit_started = 0.0
        self._edited = 0
        self._last_draft = 0.0
        self._undo: list[tuple[list[BodyState], int]] = []
        self.latencies: list[float] = []
        """Seconds from the last edit of a body's shape to its regenerated motion being on screen."""
        self._debouncer = Debouncer(self._commit_shape_edit, delay_s=DEBOUNCE_S)
        self._resync = Debouncer(lambda: self.playback.resync(self.clock.frame), delay_s=0.3)

        gui = client.gui
        gui.set_panel_label("Odoriko Studio")
        self.banner = gui.add_markdown(UNTRAINED_BANNER, visible=untrained)
        self.status = gui.add_markdown("Ready. Type a prompt and press **Generate**.")
        self.progress = gui.add_progress_bar(0.0, visible=False, animated=True)
        self.playback = PlaybackPanel(gui, on_play=self._play, on_seek=self._seek, on_speed=self._speed,
                                      on_loop=lambda loop: self.clock.set_loop(loop), on_view=self._view,
                                      on_frame_camera=self._frame_camera)
        tabs = gui.add_tab_group()
        with tabs.add_tab("Condition", viser.Icon.SPARKLES):
            self.conditions = ConditionPanel(gui, on_generate=self.generate, on_estimate=self.estimate,
                                             on_track=self._choose_track, on_audio_upload=self._upload_audio,
                                             on_pose_upload=self._upload_pose, on_mode=self._mode_changed)
        with tabs.add_tab("Bodies", viser.Icon.USERS):
            self.bodies_panel = BodiesPanel(gui, beta_names=self.beta_names, max_bodies=MAX_BODIES,
                                            on_select=self.select, on_shape=self.edit_shape,
                                            on_edit=self._edit_bodies, on_sweep=self.sweep,
                                            on_refused=lambda message: self.notify("Value refused", message))
        with tabs.add_tab("Export", viser.Icon.DOWNLOAD):
            self.export_panel = ExportPanel(gui, on_export=self.export)

        self.music = MusicPlayer(client)
        self.playback.set_audio_note(None if self.music.available else UNAVAILABLE_NOTE)
        self.clock = Clock(self._show_frame, on_wrap=self._wrapped, on_end=self._ended)
        add_stage(client.scene)
        with self._lock:
            self._rebuild_all()

    # ------------------------------------------------------------------------------------------ queries
    @property
    def key(self) -> int:
        return self.client.client_id

    def body(self, uid: int) -> BodyState:
        return next(body for body in self.bodies if body.uid == uid)

    def body_model(self, shape: Shape) -> BodyModel:
        return self.model.body(shape.gender)

    @property
    def num_frames(self) -> int:
        return max((body.clip.num_frames for body in self.bodies if body.clip is not None), default=1)

    def title(self, index: int, body: BodyState) -> str:
        summary = body.shape.summary(names=self.beta_names)
        if body.male_probability is not None:
            summary = f"estimated {summary} (p male {body.male_probability:.2f})"
        return f"{index + 1} · {summary}"

    # ------------------------------------------------------------------------------------- generation
    def generate(self) -> None:
        """Every body's motion under the condition in the panel, in one batched call."""
        spec, problem = self._panel_condition()
        if spec is None or problem:
            self.notify("Cannot generate yet", problem, color="yellow")
            return
        with self._lock:
            self._submit_motion(spec, list(self.bodies), whole=True)

    def _panel_condition(self) -> tuple[ConditionSpec | None, str | None]:
        """The panel's condition and what keeps it from being generated (None when nothing does)."""
        try:
            spec = self.conditions.spec()
        except ConditionInputError as error:
            return None, str(error)
        return spec, spec.validate()

    def edit_shape(self, shape: Shape) -> None:
        """A control changed the selected body: show it now, regenerate once edits pause."""
        with self._lock:
            body = self.body(self.selected)
            body.shape = shape
            self._edited = self.selected
            self._edit_started = time.monotonic()
            self._refresh_labels()
            if (not body.estimated and self._requested is not None
                    and self._edit_started - self._last_draft >= DRAFT_INTERVAL_S):
                self._last_draft = self._edit_started
                self._submit_draft(self._requested, body)
        self._debouncer.trigger()

    def _submit_draft(self, spec: ConditionSpec, body: BodyState) -> None:
        """While a slider moves: the body's motion at `DRAFT_STEPS` steps from the same noise. It is shown
        only if no full job was submitted for the body after it (`version`), so a draft never replaces a
        newer full result; the full motion follows when the slider is released."""
        version, shape, noise = body.version, body.shape, noise_for(spec, [body])
        steps = min(DRAFT_STEPS, spec.steps)

        def work(context: JobContext) -> MotionClip:
            return self.model.generate(
                text=spec.text, music=spec.music.encoded if spec.music else None, shapes=[shape],
                num_frames=spec.num_frames, steps=steps, guidance=spec.guidance, sampler=spec.sampler,
                seed=spec.seed, noise=noise, lock_noise=spec.lock_noise, smoothing=spec.smoothing)[0]

        def done(clip: MotionClip) -> None:
            with self._lock:
                if body not in self.bodies or body.version != version:
                    return
                body.clip = clip if body.shape == shape else self._retarget(clip, body.shape, over="first_frame")
                self._build_rig(body)  # the mesh takes the dragged shape with its draft motion
                self._sync_timeline()
                self._set_status(f"Draft of body {self._index(body.uid) + 1} ({steps} steps) while the slider "
                                 f"moves; release it for the full {spec.steps}-step motion.")

        self.jobs.submit(("draft", self.key, body.uid), work, owner=self.key, on_done=done, on_error=self._report)

    def _commit_shape_edit(self) -> None:
        with self._lock:
            body = next((body for body in self.bodies if body.uid == self._edited), None)
            if body is None:
                return
            body.version += 1
            if not body.estimated and self._requested is not None:  # queued first: what the user waits for
                self._submit_motion(self._requested, [body], whole=False, edit_started=self._edit_started)
            if body.clip is not None:  # meanwhile the old motion plays on the new body
                over = "all_frames" if body.estimated else "first_frame"
                body.clip = self._retarget(body.clip, body.shape, over=over)
            self._build_rig(body)
            self._sync_timeline()
            if body.estimated:
                self._set_status("The estimated motion now plays on the edited body. To generate for this body, "
                                 "choose text or music and press **Generate**.")

    def sweep(self, axis: str, start: float, stop: float, count: int) -> None:
        """Replace the bodies by a sweep of the selected body's shape, generated in ONE batch."""
        spec, problem = self._panel_condition()
        if spec is None or problem:
            self.notify("Cannot sweep yet", problem, color="yellow")
            return
        with self._lock:
            shapes = self.bodies_panel.sweep_shapes(axis, start, stop, count, self.body(self.selected).shape)
            replaced = len(self.bodies)
            self._remember_row()
            self._clear_bodies()
            for shape in shapes:
                self._new_body(shape)
            self.selected = self.bodies[0].uid
            self._rebuild_all()
            self._submit_motion(spec, list(self.bodies), whole=True)
        self._frame_camera()
        self.notify("Sweep", f"The sweep replaced the row of {replaced} bod{'y' if replaced == 1 else 'ies'}: "
                    "Undo (Bodies) brings it back.", color="blue")

    def _submit_motion(self, spec: ConditionSpec, bodies: list[BodyState], *, whole: bool,
                       edit_started: float | None = None) -> None:
        """Queue one `generate` for `bodies`. A `whole` row (Generate, sweep) replaces the row's pending
        request and every pending single-body one, and plays from the start once it arrives; a single body
        (a shape edit, an added body) replaces only that body's pending request."""
        for body in bodies:
            body.version += 1
        versions = {body.uid: body.version for body in bodies}
        shapes = [body.shape for body in bodies]
        noise = noise_for(spec, bodies)
        if whole:
            self._requested = spec
            self.jobs.cancel(lambda key: isinstance(key, tuple) and key[:2] == ("body", self.key))
        key: Hashable = ("motion", self.key) if whole else ("body", self.key, bodies[0].uid)
        label = f"Generating {len(bodies)} bod{'y' if len(bodies) == 1 else 'ies'}"

        def work(context: JobContext) -> list[MotionClip]:
            clips = self.model.generate(
                text=spec.text, music=spec.music.encoded if spec.music else None, shapes=shapes,
                num_frames=spec.num_frames, steps=spec.steps, guidance=spec.guidance, sampler=spec.sampler,
                seed=spec.seed, noise=noise, lock_noise=spec.lock_noise, smoothing=spec.smoothing,
                progress=context.progress)
            if spec.music is not None:
                clips = [replace(clip, metadata={**clip.metadata, "music": spec.music.name}) for clip in clips]
            return clips

        def done(clips: list[MotionClip]) -> None:
            self._deliver(dict(zip(versions, clips, strict=True)), versions, spec, restart=whole,
                          edit_started=edit_started)

        self._submit(key, work, done, label)

    def _deliver(self, clips: dict[int, MotionClip], versions: dict[int, int], spec: ConditionSpec | None, *,
                 restart: bool, edit_started: float | None = None) -> None:
        with self._lock:
            current = [body for body in self.bodies if versions.get(body.uid) == body.version]
            if not current:
                return
            if spec is not None:
                self.condition = spec
            for body in current:
                body.clip = clips[body.uid]
                if spec is not None:
                    body.male_probability = None
                    body.made_from = spec.describe()
                self._rig_of(body.uid).set_clip(body.clip, body=self.body_model(body.shape),
                                              **self._view_options(), frame=self.clock.frame)
            if spec is not None:
                self._use_music(spec.music)
                self._refresh_labels()  # an estimated body regenerated from text is no longer "estimated"
            self._refresh_measures()
            self._sync_timeline()
            if restart:  # a new condition plays from the start; a shape edit keeps the timeline as it is
                self.clock.seek(0)
                self._play(True)
                self._frame_camera()  # a walk that travels stays in view to its last step
            if edit_started is not None:
                self.latencies.append(time.monotonic() - edit_started)
                self._set_status(f"Body {self._index(current[0].uid) + 1} regenerated "
                                 f"{self.latencies[-1]:.1f} s after the edit.")
            else:
                self._set_status(f"Showing {literal(spec.describe()) if spec else 'the estimate'}.")

    # ------------------------------------------------------------------------------------- estimation
    def estimate(self) -> None:
        source = self.conditions.pose_source
        if source is None:
            self.notify("Nothing to estimate from", "Upload a video or a keypoint file first.", color="yellow")
            return
        is_video = source.suffix.lower() in VIDEO_SUFFIXES
        seed, smoothing = int(self.conditions.seed.value), float(self.conditions.smoothing.value)

        def work(context: JobContext) -> EstimationResult:
            inputs = {"video": source} if is_video else {"keypoints": source}
            return self.model.estimate(**inputs, seed=seed, smoothing=smoothing, progress=context.progress)

        def done(result: EstimationResult) -> None:
            with self._lock:
                if len(self.bodies) >= MAX_BODIES:
                    self._remove_body(self.selected)
                body = self._new_body(result.shape)
                body.male_probability = result.male_probability
                body.made_from = f"estimated from {source.stem}"
                body.version += 1
                self.selected = body.uid
                self._layout()
                self._deliver({body.uid: result.clip}, {body.uid: body.version}, None, restart=True)
                self._refresh_labels()
            self._frame_camera()

        self._submit(("estimate", self.key), work, done, f"Estimating shape and motion from {source.name}")

    # ------------------------------------------------------------------------------------------ bodies
    def select(self, uid: int) -> None:
        with self._lock:
            if any(body.uid == uid for body in self.bodies):
                self.selected = uid
                self._refresh_labels()

    def _remember_row(self) -> None:
        """Keep the row as it is now, for Undo (a sweep, an added or removed body)."""
        self._undo.append(([replace(body) for body in self.bodies], self.selected))
        del self._undo[:-UNDO_DEPTH]

    def undo(self) -> None:
        """Bring back the row before the last sweep, addition or removal, motions included."""
        with self._lock:
            if not self._undo:
                self.notify("Nothing to undo", "Undo brings back the row before a sweep, an added or a removed "
                            "body.", color="yellow")
                return
            bodies, selected = self._undo.pop()
            self.jobs.cancel(lambda key: isinstance(key, tuple) and key[1] == self.key and key[0] != "export")
            for body in bodies:
                body.version += 1  # no result still on its way may land on a restored body
            self.bodies, self.selected = bodies, selected
            self._rebuild_all()
            self._refresh_measures()
        self._frame_camera()
        self._set_status(f"Undone: the row of {len(bodies)} bod{'y' if len(bodies) == 1 else 'ies'} is back.")

    def _edit_bodies(self, action: str) -> None:
        if action == "Undo":
            self.undo()
            return
        with self._lock:
            if action in ("Add", "Duplicate") and len(self.bodies) >= MAX_BODIES:
                self.notify("Row is full", f"Compare at most {MAX_BODIES} bodies; remove one first.",
                            color="yellow")
                return
            if action == "Remove":
                if len(self.bodies) == 1:
                    self.notify("One body stays", "The last body cannot be removed.", color="yellow")
                    return
                self._remember_row()
                self._remove_body(self.selected)
                self.selected = self.bodies[-1].uid
                self._layout()
            else:
                self._remember_row()
                source = self.body(self.selected)
                duplicate = action == "Duplicate"
                other = "male" if source.shape.gender == "female" else "female"
                body = self._new_body(source.shape if duplicate else Shape(other))
                self.selected = body.uid
                if duplicate and (source.estimated or self._requested is not None and self._requested.lock_noise):
                    body.clip, body.male_probability = source.clip, source.male_probability  # the same motion
                    body.made_from = source.made_from
                self._layout()
                if body.clip is None and self._requested is not None:
                    self._submit_motion(self._requested, [body], whole=False)
            self._sync_timeline()
            self._refresh_labels()
        self._frame_camera()

    def _new_body(self, shape: Shape) -> BodyState:
        body = BodyState(uid=self._next_uid, shape=shape, noise_seed=self._next_uid,
                         color=palette_color(self._next_uid, used=[b.color for b in self.bodies]))
        self._next_uid += 1
        self.bodies.append(body)
        return body

    def _remove_body(self, uid: int) -> None:
        """Drop a body from the list; `_layout` then shifts the row."""
        self.bodies = [body for body in self.bodies if body.uid != uid]

    def _clear_bodies(self) -> None:
        self.bodies = []

    def _retarget(self, clip: MotionClip, shape: Shape, *, over: str) -> MotionClip:
        """The same SMPL parameters on another body, put back on the floor (its legs may be longer).

        `over="first_frame"` skins one frame instead of all (a third of a second for 6 s): enough for the
        moment until the regenerated motion arrives."""
        return ground(clip.with_shape(shape), self.body_model(shape), over=over)

    # -------------------------------------------------------------------------------------------- scene
    def _view_options(self) -> dict[str, bool]:
        return {"in_place": self.playback.in_place.value, "skeleton": self.playback.skeleton.value,
                "trajectory": self.playback.trajectory.value}

    def _rig(self, slot: int) -> BodyRig:
        while len(self._rigs) <= slot:
            place = len(self._rigs)
            self._rigs.append(BodyRig(self.client.scene, slot=place, on_click=lambda place=place: self._clicked(place)))
        return self._rigs[slot]

    def _rig_of(self, uid: int) -> BodyRig:
        return self._rigs[self._index(uid)]

    def _active_rigs(self) -> list[BodyRig]:
        return self._rigs[: len(self.bodies)]

    def _frame_camera(self) -> None:
        """The camera on every place the bodies reach (their lanes alone when they play in place)."""
        with self._lock:
            offsets = lane_offsets(len(self.bodies))
            paths = [] if self.playback.in_place.value else [
                body.clip.transl + offsets[index] for index, body in enumerate(self.bodies) if body.clip is not None
            ]
            count = len(self.bodies)
        frame_camera(self.client, count, paths=paths)

    def _build_rig(self, body: BodyState) -> None:
        index = self._index(body.uid)
        model = self.body_model(body.shape)
        clip = body.clip if body.clip is not None else standing_clip(model, body.shape)
        self._rig(index).build(model, body.shape, uid=body.uid, color=body.color, label=self._label(index, body),
                               offset=lane_offsets(len(self.bodies))[index], clip=clip, frame=self.clock.frame,
                               **self._view_options())

    def _rebuild_all(self) -> None:
        for body in self.bodies:
            self._build_rig(body)
        for rig in self._rigs[len(self.bodies) :]:
            rig.hide()
        self._sync_timeline()
        self._refresh_labels()

    def _layout(self) -> None:
        """Place the row again after bodies came or went: a place whose body changed is rebuilt, spare
        places are hidden."""
        offsets = lane_offsets(len(self.bodies))
        for index, body in enumerate(self.bodies):
            if self._rig(index).uid == body.uid:
                self._rigs[index].set_offset(offsets[index])
            else:
                self._build_rig(body)
        for rig in self._rigs[len(self.bodies) :]:
            rig.hide()

    def _clicked(self, slot: int) -> None:
        if slot < len(self.bodies):
            self.select(self.bodies[slot].uid)

    def _index(self, uid: int) -> int:
        return next(index for index, body in enumerate(self.bodies) if body.uid == uid)

    def _label(self, index: int, body: BodyState) -> str:
        """Two short lines over the body, narrow enough not to cover its neighbours."""
        gender, _, betas = body.shape.summary(names=self.beta_names).partition(" · ")
        if body.male_probability is not None:
            gender = f"{gender}, estimated (p male {body.male_probability:.2f})"
        return ("▶ " if body.uid == self.selected else "") + f"{index + 1} · {gender}\n{betas}"

    def _refresh_labels(self) -> None:
        rows = [BodyRow(uid=body.uid, title=self.title(index, body)) for index, body in enumerate(self.bodies)]
        for index, body in enumerate(self.bodies):
            self._rigs[index].set_label(self._label(index, body))
        count = len(self.bodies)
        self.bodies_panel.show_bodies(
            rows, selected=self.selected, shape=self.body(self.selected).shape,
            note=f"**{count} bod{'y' if count == 1 else 'ies'}** side by side. Moving a slider regenerates the "
            "selected body under the same condition and noise. Click a body in the scene to select it.")

    def _refresh_measures(self) -> None:
        """The Measures table: every body with a motion, measured on its own body (studio.measures)."""
        music = self.condition.music if self.condition is not None else None
        beats = music.beat_frames if music is not None else None
        rows = [
            (self.title(index, body), measure(body.clip, self.body_model(body.shape),
                                              music_beats=beats if body.made_from and not body.estimated else None))
            for index, body in enumerate(self.bodies) if body.clip is not None
        ]
        self.bodies_panel.measures.content = measures_table(rows) if rows else "Generate a motion to measure it."

    # ----------------------------------------------------------------------------------------- playback
    def _sync_timeline(self) -> None:
        num_frames = self.num_frames
        self.playback.set_length(num_frames)
        self.clock.set_length(num_frames)

    def _show_frame(self, frame: int) -> None:
        with self._lock:
            if self._closed:
                return
            in_place = self.playback.in_place.value
            with self.client.atomic():
                for rig in self._active_rigs():
                    rig.show(frame, in_place=in_place)
                self.playback.show_frame(frame, self.num_frames)

    def _play(self, play: bool) -> None:
        if play and self.num_frames > 1:
            self.clock.play()
            self.music.play(self.clock.seconds, speed=self.clock.speed)
        else:
            self.clock.pause()
            self.music.pause()
        self.playback.set_playing(self.clock.playing)

    def _seek(self, frame: int) -> None:
        self.clock.seek(frame)
        if self.clock.playing:
            self.music.play(self.clock.seconds, speed=self.clock.speed)
        else:
            self._resync.trigger()

    def _speed(self, speed: float) -> None:
        self.clock.set_speed(speed)
        if self.clock.playing:
            self.music.play(self.clock.seconds, speed=speed)

    def _wrapped(self) -> None:
        self.music.play(0.0, speed=self.clock.speed)

    def _ended(self) -> None:
        self.music.pause()
        self.playback.set_playing(False)

    def _view(self) -> None:
        with self._lock:
            options = self._view_options()
            for rig in self._active_rigs():
                rig.set_overlays(skeleton=options["skeleton"], trajectory=options["trajectory"])
        self._show_frame(self.clock.frame)

    def _use_music(self, music: MusicTrack | None) -> None:
        """Audio and beat strip follow the motions on screen, not the panel's current choice."""
        self.playback.set_beats(None if music is None else (music.beat_frames, music.tempo_bpm),
                                num_frames=self.num_frames)
        if music is None:
            self.music.clear()
            self._loaded_audio = None
        elif self._loaded_audio != music.path and music.path in self._music_samples:
            self.music.load(self._music_samples[music.path])
            self._loaded_audio = music.path

    # ------------------------------------------------------------------------------------ conditions
    def _mode_changed(self, mode: Mode) -> None:
        self._set_status(MODE_HINTS[mode])

    def _choose_track(self, name: str) -> None:
        path = self.conditions.track_path(name)
        if path is None:
            self.conditions.set_music(None)
            return

        def work(context: JobContext) -> tuple[MusicTrack, np.ndarray]:
            encoded = self.model.encode_music(path)
            samples = read_samples(path, max_seconds=MAX_SECONDS) if self.music.available else np.zeros(0)
            return MusicTrack(name=name, path=path, encoded=encoded), samples

        def done(result: tuple[MusicTrack, np.ndarray]) -> None:
            track, samples = result
            self._music_samples[track.path] = samples
            self.conditions.set_music(track)
            self._set_status(f"Loaded {literal(track.name)}: press **Generate** to dance to it.")

        bundled = self.tracks.get(path)
        if bundled is not None:  # read once at launch for every tab
            done((MusicTrack(name=name, path=path, encoded=bundled[0]), bundled[1]))
            return
        self._submit(("music", self.key), work, done, f"Reading the beats of {name}")

    def _upload_audio(self, name: str, content: bytes) -> None:
        path = self._save_upload(name, content)
        if path is None:
            return
        self.conditions.add_track(path.name, path)
        self._choose_track(path.name)

    def _upload_pose(self, name: str, content: bytes) -> None:
        path = self._save_upload(name, content)
        if path is None:
            return
        previous = self.conditions.pose_source
        if previous is not None and previous != path:  # one pose upload at a time stays on disk
            if previous.is_dir():
                shutil.rmtree(previous, ignore_errors=True)
            else:
                previous.unlink(missing_ok=True)
        suffix = path.suffix.lower()
        if suffix in VIDEO_SUFFIXES and not video_estimation_available():  # say so now, not after Estimate
            path.unlink(missing_ok=True)
            self.notify("Video estimation is not installed", MISSING_DETECTOR_MESSAGE)
            return
        if suffix == ".zip":
            try:
                path = self._unpack_openpose(path)
            except (zipfile.BadZipFile, ConditionInputError) as error:
                self.notify("Cannot read the upload", str(error))
                return
        elif suffix not in (*KEYPOINT_SUFFIXES, *VIDEO_SUFFIXES):
            path.unlink(missing_ok=True)
            self.notify("Unsupported upload", f"{name} is neither a video ({', '.join(VIDEO_SUFFIXES)}) nor "
                        "keypoints (.npy, .npz, or a .zip of OpenPose JSON files).")
            return
        kind = "video" if suffix in VIDEO_SUFFIXES else "keypoints"
        self.conditions.set_pose_source(path, f"Ready to estimate from **{literal(name)}** ({kind}).")

    def _save_upload(self, name: str, content: bytes) -> Path | None:
        """The upload in this tab's folder, or None (and a message) when it cannot be kept."""
        try:
            return save_upload(self.workdir, name, content)
        except ConditionInputError as error:
            self.notify("Cannot keep the upload", str(error))
            return None

    def _unpack_openpose(self, archive: Path) -> Path:
        def closed() -> bool:
            with self._lock:
                return self._closed

        return unpack_openpose(archive, cancelled=closed)

    # ------------------------------------------------------------------------------------------- export
    def export(self, format: str, everyone: bool) -> None:
        with self._lock:
            chosen = self.bodies if everyone else [self.body(self.selected)]
            bodies = [body for body in chosen if body.clip is not None]
            clips = [body.clip for body in bodies]
            origins = {body.made_from for body in bodies}
            condition = origins.pop() if len(origins) == 1 else "comparison"
        if not clips:
            self.notify("Nothing to export yet", "Generate or estimate a motion first.", color="yellow")
            return
        models = [self.body_model(clip.shape) for clip in clips]

        def work(context: JobContext) -> ExportedFile:
            return build_export(clips, format=format, bodies=models, condition=condition,
                                beta_names=self.beta_names)

        def done(exported: ExportedFile) -> None:
            self.client.send_file_download(exported.name, exported.data, save_immediately=True)
            self._set_status(f"Exported {literal(exported.name)} ({len(exported.data) / 1024:.0f} KiB).")

        self._submit(("export", self.key), work, done, f"Exporting {len(clips)} clip(s) as {format}")

    # ------------------------------------------------------------------------------------------ jobs/ui
    def _submit(self, key: Hashable, work: Callable[[JobContext], T], done: Callable[[T], None], label: str) -> None:
        """Queue a job with this tab's progress bar and error reporting wired in."""
        with self._lock:
            self._pending += 1

        def start() -> None:
            self._set_status(f"Working: {literal(label)}…")
            self.progress.value = 0.0
            self.progress.visible = True

        def settled() -> None:
            with self._lock:
                self._pending -= 1
                idle = self._pending == 0
            if idle:
                self.progress.visible = False

        self.jobs.submit(key, work, owner=self.key, on_done=done, on_error=self._report, on_start=start,
                         on_progress=lambda fraction: setattr(self.progress, "value", 100.0 * fraction),
                         on_settled=settled)
        ahead = self.jobs.jobs_ahead(key)
        if ahead:
            self._set_status(f"Queued: {literal(label)} ({ahead} job(s) ahead).")

    def _report(self, error: BaseException) -> None:
        if isinstance(error, ConditionInputError):  # written for users: shown verbatim
            self.notify("Check the input", str(error))
        elif isinstance(error, ValueError):
            self.notify("Cannot do that", str(error))
        else:
            logger.error("job failed", exc_info=error)
            self.notify("Something went wrong", f"{type(error).__name__}: {error}. The server log has details.")
        self._set_status("The last request failed; see the message.")

    def notify(self, title: str, body: str, *, color: str = "red") -> None:
        self.client.add_notification(title, body, color=color, auto_close_seconds=12.0)  # type: ignore[arg-type]

    def _set_status(self, text: str) -> None:
        self.status.content = text

    def close(self) -> None:
        """The tab went away: stop its clock and timers, drop its jobs and its uploads."""
        with self._lock:
            self._closed = True
        self._debouncer.cancel()
        self._resync.cancel()
        self.clock.close()
        self.jobs.cancel(lambda key: isinstance(key, tuple) and key[1] == self.key)
        shutil.rmtree(self.workdir, ignore_errors=True)
