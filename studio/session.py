"""One browser tab's studio: it wires the panels to the tab's parts and turns edits into generation jobs.

The parts, each in its own module: `Tab` (client, jobs, lock, status), `Lineup` (the bodies, as state),
`Viewport` (scene, camera, playback), `MusicInput` and `PoseInput` (the files behind a condition), and
the export job. What stays here is generation: Generate, sweeps, shape edits with their drafts, and
adding, removing and undoing bodies, because each of those changes the lineup and asks the model for
motion in one step.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import NamedTuple

import viser

from odoriko_core.body import BodyModel, Shape
from odoriko_core.conditions.base import ConditionInputError
from odoriko_core.motion import MotionClip, ground
from odoriko_core.pipeline import EstimationResult, Odoriko
from studio.lineup import MAX_BODIES, BodyState, Lineup
from studio.music_input import MusicInput
from studio.panels.bodies_panel import BodiesPanel
from studio.panels.condition_panel import ConditionPanel, ConditionSpec, Mode
from studio.panels.export_panel import ExportPanel, export_request, submit_export
from studio.panels.measures import BodyMeasures, measure
from studio.panels.pinned import add_pinned_folder
from studio.pose_input import PoseInput
from studio.projects import ClosedTab, Projects
from studio.row_edits import RowEdits
from studio.sampling import noise_for, sample
from studio.server.jobs import JobContext, JobQueue
from studio.server.markup import literal
from studio.shape_edits import ShapeEdits
from studio.stage.audio import TrackLibrary
from studio.stage.viewport import Viewport
from studio.tab import Tab

MODE_HINTS: dict[str, str] = {
    "text": "Type a prompt (or pick an example) and press **Generate**.",
    "music": "Choose a demo track or upload a song, then press **Generate**.",
    "text + music": "Type a prompt and choose a song: the motion follows both.",
    "video / keypoints": "Upload a video or keypoints and press **Estimate**: the estimated body joins the row.",
}
UNTRAINED_BANNER = "**Untrained model:** motions are noise until the demo checkpoint ships."


class _Measured(NamedTuple):
    """A body's measures and what they were measured on."""

    clip: MotionClip
    gender: str
    beats: tuple[int, ...] | None
    measures: BodyMeasures

    def measures_the(self, clip: MotionClip, gender: str, beats: tuple[int, ...] | None) -> bool:
        return self.clip is clip and self.gender == gender and self.beats == beats


class Session:
    """The studio of one browser tab."""

    def __init__(
        self,
        client: viser.ClientHandle,
        *,
        model: Odoriko,
        jobs: JobQueue,
        untrained: bool,
        workdir: Path,
        tracks: TrackLibrary | None = None,
        closed_tab: ClosedTab | None = None,
        shadows: bool = False,
    ) -> None:
        """`closed_tab`, the project of the tab that closed last, is offered back (a reload restores);
        `shadows` is the View panel's first setting."""
        self.model = model
        self.lineup = Lineup(Shape("female"), beta_names=model.body("neutral").data.beta_names)
        self._measured: dict[int, _Measured] = {}
        """Per body uid, what was measured last and its measures."""

        gui = client.gui
        gui.set_panel_label("Odoriko Studio")
        self.banner = gui.add_markdown(UNTRAINED_BANNER, visible=untrained)
        restore = gui.add_button("Restore the last closed tab", icon=viser.Icon.HISTORY, visible=False)
        # The controls stay hidden until every handler behind them exists (the end of this constructor):
        # viser sends each control the moment it is added, and a click on one whose handler, or whose
        # handler's collaborators, were not in place yet was lost.
        timeline = add_pinned_folder(gui, "Timeline", visible=False)
        with timeline:
            self.tab = Tab(client, jobs=jobs, workdir=workdir)
        self.viewport = Viewport(
            self.tab,
            lineup=self.lineup,
            body_model=self.body_model,
            on_select=self.select,
            pinned=timeline,
            shadows=shadows,
        )
        guarded = self.tab.guarded
        tabs = gui.add_tab_group(visible=False)
        with tabs.add_tab("Condition", viser.Icon.SPARKLES):
            self.conditions = ConditionPanel(
                gui,
                on_generate=guarded(self.generate),
                on_estimate=guarded(lambda: self.poses.estimate()),
                on_track=guarded(lambda name: self.songs.choose(name)),
                on_audio_upload=guarded(lambda name, data: self.songs.upload(name, data)),
                on_pose_upload=guarded(lambda name, data: self.poses.upload(name, data)),
                on_mode=guarded(self._mode_changed),
                on_refused=self.tab.refuse,
            )
        with tabs.add_tab("Bodies", viser.Icon.USERS):
            self.bodies_panel = BodiesPanel(
                gui,
                beta_names=self.lineup.beta_names,
                max_bodies=MAX_BODIES,
                on_select=guarded(self.select),
                on_shape=guarded(lambda shape: self.shape_edits.edit(shape)),
                on_edit=guarded(lambda action: self.row_edits.edit(action)),
                on_sweep=guarded(self.sweep),
                on_take=guarded(lambda action, index: self.row_edits.use_take(action, index)),
                on_refused=self.tab.refuse,
            )
        with tabs.add_tab("Export", viser.Icon.DOWNLOAD):
            self.export_panel = ExportPanel(
                gui,
                on_export=guarded(self.export),
                on_save_project=guarded(lambda: self.projects.save()),
                on_open_project=guarded(lambda name, data: self.projects.open(data, name=name)),
                on_refused=self.tab.refuse,
            )
        self.songs = MusicInput(
            self.tab,
            model=model,
            tracks=tracks or TrackLibrary(),
            conditions=self.conditions,
            player=self.viewport.music,
        )
        self.poses = PoseInput(self.tab, model=model, conditions=self.conditions, on_estimated=self._estimated)
        self.projects = Projects(
            self.tab,
            model=model,
            lineup=self.lineup,
            conditions=self.conditions,
            songs=self.songs,
            restore_button=restore,
            on_replaced=self._row_replaced,
            on_taken_back=self._rebuild_row,
            on_resumed=self._project_resumed,
        )
        self.row_edits = RowEdits(
            self.tab,
            lineup=self.lineup,
            viewport=self.viewport,
            requested=lambda: self.lineup.requested,
            submit_motion=lambda spec, bodies: self._submit_motion(spec, bodies, whole=False),
            on_changed=self._refresh_row,
            on_history=self._history_walked,
        )
        self.shape_edits = ShapeEdits(
            self.tab,
            model=model,
            lineup=self.lineup,
            viewport=self.viewport,
            requested=lambda: self.lineup.requested,
            submit_motion=lambda spec, bodies, started: self._submit_motion(
                spec, bodies, whole=False, edit_started=started
            ),
            retarget=lambda clip, shape, over: self._retarget(clip, shape, over=over),
            on_shape=self._refresh_labels,
        )
        with self.tab.lock:
            self._rebuild()
        self.controls: tuple[viser.GuiFolderHandle, viser.GuiTabGroupHandle] = (timeline, tabs)
        for container in self.controls:
            container.visible = True
        self.projects.offer(closed_tab)

    @property
    def condition(self) -> ConditionSpec | None:
        """The condition the shown motions were generated under (the row's: Undo brings it back with them)."""
        return self.lineup.condition

    @property
    def key(self) -> int:
        return self.tab.key

    def body_model(self, shape: Shape) -> BodyModel:
        return self.model.body(shape.gender)

    # ------------------------------------------------------------------------------------- generation
    def generate(self) -> None:
        """Every body's motion under the condition in the panel, in one batched call."""
        spec = self._panel_condition("Cannot generate yet")
        if spec is not None:
            with self.tab.lock:
                self.lineup.remember(f"Generate: {spec.describe()[:60]}")
                self._submit_motion(spec, list(self.lineup.bodies), whole=True)

    def _panel_condition(self, refusal: str) -> ConditionSpec | None:
        """The panel's condition, or None (and `refusal` with the reason) when it cannot be generated."""
        try:
            spec = self.conditions.spec()
        except ConditionInputError as error:
            problem: str | None = str(error)
        else:
            problem = spec.validate()
        if problem:
            self.tab.notify(refusal, problem, color="yellow")
            return None
        return spec

    def sweep(self, axis: str, start: float, stop: float, count: int) -> None:
        """Replace the bodies by a sweep of the selected body's shape, generated in ONE batch."""
        spec = self._panel_condition("Cannot sweep yet")
        if spec is None:
            return
        with self.tab.lock:
            shapes = self.bodies_panel.sweep_shapes(axis, start, stop, count, self.lineup.selected_body.shape)
            replaced = len(self.lineup)
            self.lineup.remember(f"Sweep of {axis} over {count} bodies")
            self.lineup.replace_all(shapes, swept_beta=self.bodies_panel.swept_beta(axis))
            self._rebuild()
            self._submit_motion(spec, list(self.lineup.bodies), whole=True)
        self.viewport.frame_camera()
        self.tab.notify(
            "Sweep",
            f"The sweep replaced the row of {replaced} bod{'y' if replaced == 1 else 'ies'}: "
            "Undo (Bodies) brings it back.",
            color="blue",
        )

    def _submit_motion(
        self, spec: ConditionSpec, bodies: list[BodyState], *, whole: bool, edit_started: float | None = None
    ) -> None:
        """Queue one `generate` for `bodies`. A `whole` row (Generate, sweep) replaces the row's pending
        request and every pending single-body one, and plays from the start once it arrives; a single body
        (a shape edit, an added body) replaces only that body's pending request."""
        for body in bodies:
            body.version += 1
        versions = {body.uid: body.version for body in bodies}
        shapes = [body.shape for body in bodies]
        noise = noise_for(spec, bodies)
        if whole:
            self.lineup.requested = spec
            self.shape_edits.cancel()
            self.tab.jobs.cancel(lambda key: self.tab.owns(key, "body"))
        key = self.tab.job_key("motion") if whole else self.tab.job_key("body", bodies[0].uid)
        label = f"Generating {len(bodies)} bod{'y' if len(bodies) == 1 else 'ies'}"
        # A released edit: the old motion would only be drawn until the new one replaces it, so the row
        # stands still meanwhile, leaving the cores to the sampler (Viewport.hold).
        release = self.viewport.hold() if edit_started is not None else None

        def work(context: JobContext) -> list[MotionClip]:
            return sample(self.model, spec, shapes, noise, progress=context.step)

        def done(clips: list[MotionClip]) -> None:
            self._deliver(
                dict(zip(versions, clips, strict=True)), versions, spec, restart=whole, edit_started=edit_started
            )

        self.tab.submit(key, work, done, label, on_settled=release)

    def _deliver(
        self,
        clips: dict[int, MotionClip],
        versions: dict[int, int],
        spec: ConditionSpec | None,
        *,
        restart: bool,
        edit_started: float | None = None,
    ) -> None:
        with self.tab.lock:
            current = [body for body in self.lineup.bodies if versions.get(body.uid) == body.version]
            if not current:
                return
            if spec is not None:
                self.lineup.condition = spec
            for body in current:
                body.clip, body.draft = clips[body.uid], False
                if spec is not None:
                    body.male_probability = body.source_keypoints = None
                    body.made_from = spec.describe()
                    body.soundtrack = None if spec.music is None else spec.music.path
                body.keep_take(None if spec is None else spec.seed)
                self.viewport.set_motion(body)
            if spec is not None:
                music = spec.music
                self.viewport.use_music(music, None if music is None else self.songs.samples.get(music.path))
                self._refresh_labels()  # an estimated body regenerated from text is no longer "estimated"
            self.viewport.sync_timeline()
            if restart:  # a new condition plays from the start; a shape edit keeps the timeline as it is
                self.viewport.restart()
                self.viewport.frame_camera()  # a walk that travels stays in view to its last step
            if edit_started is not None:
                took = self.shape_edits.delivered(edit_started)
                self.tab.set_status(f"Body {self.lineup.index(current[0].uid) + 1} {took}.")
            else:
                self.tab.set_status(f"Showing {literal(spec.describe()) if spec else 'the estimate'}.")
            self._refresh_measures()  # after the motion is on screen: the table is not what an edit waits for

    def _estimated(self, result: EstimationResult, source: Path) -> None:
        """An estimate joins the row as a new, selected body (the last one gives way when the row is full)."""
        with self.tab.lock:
            self.lineup.remember(f"Estimate from {source.stem}")
            if len(self.lineup) >= MAX_BODIES:
                self.lineup.remove(self.lineup.selected)
            body = self.lineup.add(result.shape)
            body.male_probability = result.male_probability
            body.source_keypoints = result.keypoints
            body.made_from = f"estimated from {source.stem}"
            body.version += 1
            self.lineup.selected = body.uid
            self.viewport.layout()
            self._deliver({body.uid: result.clip}, {body.uid: body.version}, None, restart=True)
            self._refresh_labels()
        self.viewport.frame_camera()

    def _retarget(self, clip: MotionClip, shape: Shape, *, over: str) -> MotionClip:
        """The same SMPL parameters on another body, put back on the floor (its legs may be longer).

        `over="first_frame"` skins one frame instead of all (a third of a second for 6 s): enough for the
        moment until the regenerated motion arrives."""
        return ground(clip.with_shape(shape), self.body_model(shape), over=over)

    # ------------------------------------------------------------------------------------------ bodies
    def select(self, uid: int) -> None:
        with self.tab.lock:
            if self.lineup.find(uid) is None:
                return
            self.lineup.selected = uid
            self._refresh_labels()
        if self.viewport.panel.camera.value == "Frame selected":
            self.viewport.frame_camera()

    def _rebuild(self) -> None:
        self.viewport.rebuild_all()
        self._refresh_labels()

    def _refresh_row(self) -> None:
        self._refresh_labels()
        self._refresh_measures()

    def _refresh_labels(self) -> None:
        self.viewport.refresh_labels()
        self.bodies_panel.show_lineup(self.lineup)

    def _refresh_measures(self) -> None:
        """The Measures table (and a sweep's plot): every body with a motion, measured on its own body. A
        body's measures are kept until its clip, its gender or the beats change: an edit of one body in a
        row of six measures one clip, not six."""
        music = self.lineup.condition.music if self.lineup.condition is not None else None
        beats = music.beat_frames if music is not None else None
        kept, self._measured = self._measured, {}
        rows = []
        for index, body in enumerate(self.lineup.bodies):
            if body.clip is None:
                continue
            own_beats = beats if body.made_from and not body.estimated else None
            previous = kept.get(body.uid)
            if previous is None or not previous.measures_the(body.clip, body.shape.gender, own_beats):
                measures = measure(body.clip, self.body_model(body.shape), music_beats=own_beats)
                previous = _Measured(body.clip, body.shape.gender, own_beats, measures)
            self._measured[body.uid] = previous
            rows.append((f"{index + 1}", self.lineup.title(index, body), body.shape, previous.measures))
        self.bodies_panel.show_measures(rows, swept_beta=self.lineup.swept_beta)

    # ----------------------------------------------------------------------------------------- projects
    def _row_replaced(self) -> None:
        """An opened project replaced the row: nothing generates until its condition is back. The scene and
        the measures are made first: if either fails, the tab's condition is still its own."""
        with self.tab.lock:
            self._rebuild_row()
            self.lineup.condition = self.lineup.requested = None
            self.viewport.use_music(None, None)
        self.viewport.frame_camera()

    def _history_walked(self) -> None:
        """Undo or Redo brought back a row: its scene, its lists and measures, and the song its motions
        dance to (the shown condition came back with them); a gesture in progress ends."""
        self.shape_edits.cancel()
        self._rebuild_row()
        music = self.lineup.condition.music if self.lineup.condition is not None else None
        self.viewport.use_music(music, None if music is None else self.songs.samples.get(music.path))
        self.viewport.sync_timeline()

    def _rebuild_row(self) -> None:
        """The scene, the lists and the measures of the row as it is now."""
        with self.tab.lock:
            self._rebuild()
            self._refresh_measures()

    def _project_resumed(self, has_condition: bool) -> None:
        """The opened project's condition (and song) is in the panel: edits regenerate under it."""
        spec = self._panel_condition("The project's condition cannot generate") if has_condition else None
        with self.tab.lock:
            self.lineup.condition = self.lineup.requested = spec
            if spec is not None and spec.music is not None:
                self.viewport.use_music(spec.music, self.songs.samples.get(spec.music.path))
            self._refresh_measures()
            self.viewport.restart()

    # ------------------------------------------------------------------------------------------- export
    def export(self, everyone: bool) -> None:
        try:
            choice = self.export_panel.choice()
        except ConditionInputError as error:
            self.tab.refuse(str(error))
            return
        with self.tab.lock:
            request = export_request(
                self.lineup, body_model=self.body_model, everyone=everyone, frames=self.viewport.clock.range
            )
        if request is None:
            self.tab.notify("Nothing to export yet", "Generate or estimate a motion first.", color="yellow")
            return
        submit_export(self.tab, request, choice=choice, beta_names=self.lineup.beta_names)

    # ------------------------------------------------------------------------------------------ tab
    def _mode_changed(self, mode: Mode) -> None:
        self.tab.set_status(MODE_HINTS[mode])

    def close(self) -> None:
        """The tab went away: stop its clock and timers, drop its jobs and its uploads."""
        with self.tab.lock:
            self.tab.closed = True
        self.shape_edits.cancel()
        self.bodies_panel.close()
        self.viewport.close()
        self.tab.jobs.cancel(lambda key: self.tab.owns(key))
        shutil.rmtree(self.tab.workdir, ignore_errors=True)
