"""A real studio session driven from the server side (a raw WebSocket client stands in for the browser):
drafts while a slider moves, and undo of a sweep."""

from __future__ import annotations

import re
import threading
import time
from collections.abc import Callable, Iterator

import numpy as np
import pytest
from studio_clients import bare_tab, free_port, send_value, text_spec, trigger_command

from odoriko_core.body import Shape
from odoriko_core.pipeline import Odoriko
from studio.panels.condition_panel import ConditionSpec
from studio.sampling import noise_for
from studio.server.app import Studio
from studio.server.jobs import JobContext
from studio.session import Session
from studio.shape_edits import DEBOUNCE_S, DRAFT_STEPS

WAIT_S = 60.0


@pytest.fixture(scope="module")
def session() -> Iterator[tuple[Studio, Session]]:
    studio = Studio(Odoriko.untrained(), untrained=True, port=free_port())
    try:
        with bare_tab(studio) as tab:
            yield studio, tab
    finally:
        studio.stop()


def _spec() -> ConditionSpec:
    return text_spec("a person waves", num_frames=20, steps=10)


def _short_condition(tab: Session, prompt: str) -> None:
    """A one-second clip at two steps: enough motion to test the row's bookkeeping, quickly."""
    tab.conditions.prompt.value = prompt
    tab.conditions.seconds.value = 1.0
    tab.conditions.steps.value = 2


def _generate_short(studio: Studio, tab: Session, prompt: str) -> None:
    """Generate the row under a short condition of `prompt` and wait for it."""
    _short_condition(tab, prompt)
    tab.generate()
    _settle(studio, tab)


def _settle(studio: Studio, tab: Session) -> None:
    """Wait for the tab's queued jobs: a job of the same owner runs after them."""
    done = threading.Event()
    studio.jobs.submit("barrier", lambda _: None, owner=tab.key, on_done=lambda _: done.set(), on_error=print)
    assert done.wait(WAIT_S)


def _expected(studio: Studio, session: Session, shape: Shape, steps: int) -> np.ndarray:
    spec, body = _spec(), session.lineup.bodies[0]
    clip = studio.model.generate(
        text=spec.text,
        shapes=[shape],
        num_frames=spec.num_frames,
        steps=steps,
        guidance=spec.guidance,
        seed=spec.seed,
        noise=noise_for(spec, [body]),
        smoothing=spec.smoothing,
    )[0]
    return clip.body_pose


def test_a_draft_shows_the_dragged_shape(session: tuple[Studio, Session]) -> None:
    studio, tab = session
    tab.lineup.requested = _spec()
    dragged = Shape("female", [1.5] + [0.0] * 9)
    tab.shape_edits._last_draft = 0.0
    tab.shape_edits.edit(dragged)
    tab.shape_edits._debouncer.cancel()  # still dragging: no release yet
    _settle(studio, tab)
    np.testing.assert_allclose(
        tab.lineup.bodies[0].clip.body_pose, _expected(studio, tab, dragged, DRAFT_STEPS), atol=1e-5
    )
    assert "Draft" in tab.tab.status.content
    body = tab.lineup.bodies[0]
    assert body.draft and "draft" in tab.viewport.shown_label(0)  # said on the body too
    tab.shape_edits._commit()  # released: the draft stays until the full motion replaces it
    assert body.draft
    _settle(studio, tab)
    assert not body.draft and "draft" not in tab.viewport.shown_label(0)


def test_a_draft_never_replaces_a_newer_full_result(
    session: tuple[Studio, Session], monkeypatch: pytest.MonkeyPatch
) -> None:
    studio, tab = session
    shown: list[str] = []
    set_status = tab.tab.set_status
    monkeypatch.setattr(tab.tab, "set_status", lambda text: (shown.append(text), set_status(text)))
    tab.lineup.requested = _spec()
    gate = threading.Event()
    studio.jobs.submit("hold", lambda _: gate.wait(WAIT_S), owner="test", on_done=lambda _: None, on_error=print)
    released = Shape("female", [-1.0] + [0.0] * 9)
    tab.shape_edits._last_draft = 0.0
    tab.shape_edits.edit(released)  # a draft is queued behind the held job ...
    tab.shape_edits._debouncer.cancel()
    tab.shape_edits._commit()  # ... then the slider is released: the full job is queued after it
    gate.set()
    _settle(studio, tab)
    full = _expected(studio, tab, released, _spec().steps)
    np.testing.assert_allclose(tab.lineup.bodies[0].clip.body_pose, full, atol=1e-5)
    assert "regenerated" in tab.tab.status.content
    assert not any(text.startswith("Draft") for text in shown), shown  # the stale draft never showed


def test_a_tick_that_waited_behind_a_seek_shows_the_seeked_frame(session: tuple[Studio, Session]) -> None:
    """A playback tick blocked on the tab's lock (a generation's result being built) must not paint its own,
    older frame over the frame the user typed meanwhile."""
    _studio, tab = session
    assert tab.lineup.num_frames >= 10, "the tests above leave a 20-frame clip"
    viewport = tab.viewport
    with tab.tab.lock:
        viewport.play(True)
        time.sleep(0.3)  # the clock's thread is now waiting for the lock with the frame it reached
        viewport.play(False)
        viewport.clock.seek(7)
    time.sleep(0.3)  # the waiting tick runs now
    assert viewport.clock.frame == 7
    assert viewport.panel.time.content.endswith("· frame 7"), viewport.panel.time.content


def test_undo_brings_back_the_row_a_sweep_replaced(session: tuple[Studio, Session]) -> None:
    from studio.panels.bodies_panel import beta_label

    studio, tab = session
    _short_condition(tab, "a person walks")
    before = [(body.uid, body.shape, body.clip) for body in tab.lineup.bodies]
    tab.sweep(beta_label(0, tab.lineup.beta_names[0]), -1.0, 1.0, 3)
    assert len(tab.lineup.bodies) == 3
    _settle(studio, tab)
    tab.row_edits.walk_history(redo=False)
    assert [(body.uid, body.shape, body.clip) for body in tab.lineup.bodies] == before
    _settle(studio, tab)  # the sweep's result, if still on its way, does not land on the restored row
    assert [(body.uid, body.shape, body.clip) for body in tab.lineup.bodies] == before
    tab.row_edits.walk_history(redo=False)  # nothing left: a message, no change
    assert [body.uid for body in tab.lineup.bodies] == [uid for uid, _, _ in before]


def test_undo_and_redo_across_a_generate_restore_exactly_what_was_there(session: tuple[Studio, Session]) -> None:
    """An Undo that skipped a Generate brought an old walk back under the new condition; each Generate is
    now a step of the history, and Redo brings back what Undo took, condition and all."""
    studio, tab = session
    _generate_short(studio, tab, "a person walks")
    walk_row, walk_condition = _row(tab), tab.lineup.condition
    _generate_short(studio, tab, "a person jumps")
    jump_row, jump_condition = _row(tab), tab.lineup.condition
    assert jump_row != walk_row and tab.lineup.next_undo == "Generate: a person jumps"
    assert "Undo: Generate: a person jumps" in tab.bodies_panel.history_note.content
    tab.row_edits.walk_history(redo=False)
    _settle(studio, tab)
    assert _row(tab) == walk_row and tab.lineup.condition == tab.lineup.requested == walk_condition
    assert tab.tab.status.content == "Undone: Generate: a person jumps."
    tab.row_edits.walk_history(redo=True)
    _settle(studio, tab)
    assert _row(tab) == jump_row and tab.lineup.condition == jump_condition
    assert tab.tab.status.content == "Redone: Generate: a person jumps."
    tab.row_edits.walk_history(redo=True)  # nothing more: a message, no change
    assert _row(tab) == jump_row


def test_ctrl_z_and_ctrl_shift_z_undo_and_redo(session: tuple[Studio, Session]) -> None:
    studio, tab = session
    _generate_short(studio, tab, "a person waves")
    count = len(tab.lineup)
    tab.row_edits.edit("Add")
    _settle(studio, tab)
    assert len(tab.lineup) == count + 1 and tab.lineup.next_undo == f"Add body {count + 1}"
    trigger_command(tab, tab.bodies_panel.history_keys["Undo"])
    _wait(lambda: len(tab.lineup) == count, what="Ctrl+Z to take the added body back")
    trigger_command(tab, tab.bodies_panel.history_keys["Redo"])
    _wait(lambda: len(tab.lineup) == count + 1, what="Ctrl+Shift+Z to bring it back")
    tab.row_edits.walk_history(redo=False)


def test_a_beta_typed_right_after_a_selection_edits_the_new_body(session: tuple[Studio, Session]) -> None:
    """The two values go out one after the other, as a page sends them; viser handles them on a pool of
    threads, where the selection's loading of the new body's shape overwrote the typed value."""
    studio, tab = session
    tab.row_edits.edit("Add")
    _settle(studio, tab)
    first, second = tab.lineup.bodies[-2], tab.lineup.bodies[-1]
    panel = tab.bodies_panel
    for attempt in range(5):
        tab.select(first.uid)
        value = round(0.5 + 0.1 * attempt, 1)
        send_value(tab, panel.body, tab.lineup.title(len(tab.lineup) - 1, second))
        send_value(tab, panel.betas[2], value)
        _wait(  # the body takes the value, then the panel shows it again (after the selection's load)
            lambda value=value: second.shape.betas[2] == value and panel.betas[2].value == value,
            what=f"β2 = {value} on the selected body and in its slider",
        )
        assert tab.lineup.selected == second.uid and first.shape.betas[2] == 0.0
    tab.row_edits.walk_history(redo=False)


def test_the_song_loops_in_the_browser_with_the_timeline(
    session: tuple[Studio, Session], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A restart sent from the server at each wrap of the picture reached the page ≈ 0.3 s late: the page
    now holds one turn of the timeline's samples and loops them itself."""
    from studio.panels.condition_panel import MusicTrack, demo_tracks
    from studio.stage.audio import AVAILABLE, read_samples

    if not AVAILABLE:
        pytest.skip("viser-audio is not installed")
    studio, tab = session
    _generate_short(studio, tab, "a person waves")
    name, path = next(iter(demo_tracks().items()))
    song = MusicTrack(name=name, path=path, encoded=studio.model.encode_music(path))
    viewport = tab.viewport
    with tab.tab.lock:
        viewport.use_music(song, read_samples(path, max_seconds=30))
    seconds = tab.lineup.num_frames / 20
    assert viewport.music.loaded == (pytest.approx(seconds, abs=1e-4), True)
    played: list[float] = []
    monkeypatch.setattr(viewport.music, "play", lambda offset, **_: played.append(offset))
    viewport.play(True)
    time.sleep(2.5 * seconds)  # two wraps of the picture
    assert len(played) == 1  # the one start, and nothing at the wraps
    viewport.panel.loop.value = False
    assert viewport.music.loaded == (pytest.approx(seconds, abs=1e-4), False)
    viewport.panel.loop.value = True
    with tab.tab.lock:
        viewport.use_music(None, None)
    assert viewport.music.loaded is None


def test_frame_selected_frames_the_selected_body_alone(session: tuple[Studio, Session]) -> None:
    studio, tab = session
    _generate_short(studio, tab, "a person waves")
    while len(tab.lineup) < 3:
        tab.row_edits.edit("Add")
    _settle(studio, tab)
    tab.viewport.panel.camera.value = "Frame selected"
    targets = []
    for body in tab.lineup.bodies:
        tab.select(body.uid)
        assert tab.viewport.camera is not None
        targets.append(tab.viewport.camera.look_at[0])
    assert targets[0] > targets[1] > targets[2]  # each body's own lane, first on the left (+x)
    tab.viewport.panel.camera.value = "Frame all"
    tab.viewport.frame_camera()
    assert targets[2] < tab.viewport.camera.look_at[0] < targets[0]
    # Neighbours' labels stand a label's height apart (40 px of the page's 800 at the row's distance),
    # so they never share a line however wide their text.
    with tab.tab.lock:
        heights = [tab.viewport.label_position(index)[2] for index in range(3)]
    pose = tab.viewport.camera
    distance = float(np.linalg.norm(np.asarray(pose.position) - np.asarray(pose.look_at)))
    label_m = 40 * 2 * distance * np.tan(pose.fov / 2) / 800
    assert heights[1] - heights[0] > 0.5 * label_m and heights[1] - heights[2] > 0.5 * label_m
    for _ in range(2):
        tab.row_edits.walk_history(redo=False)


def _wait(condition: Callable[[], bool], *, what: str) -> None:
    deadline = time.monotonic() + WAIT_S
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.05)


def test_undo_brings_back_the_shape_and_motion_from_before_an_edit(session: tuple[Studio, Session]) -> None:
    """One gesture (several values in a row) is one Undo: the shape and the motion from before it."""
    studio, tab = session
    _generate_short(studio, tab, "a person waves")
    before = _row(tab)
    body = tab.lineup.selected_body
    for value in (0.5, 1.0, 1.5):  # a drag: edits closer together than the debounce
        tab.shape_edits.edit(body.shape.with_beta(1, value))
    time.sleep(2 * DEBOUNCE_S)
    _settle(studio, tab)
    assert tab.lineup.selected_body.shape.betas[1] == 1.5 and _row(tab) != before
    tab.row_edits.walk_history(redo=False)
    assert _row(tab) == before
    assert tab.bodies_panel.betas[1].value == before[[b.uid for b in tab.lineup.bodies].index(body.uid)][0].betas[1]


def _row(tab: Session) -> list[tuple]:
    return [
        (body.shape, body.color, body.made_from, None if body.clip is None else body.clip.body_pose.tobytes())
        for body in tab.lineup.bodies
    ]


def test_a_saved_project_reopens_equal_and_undo_brings_the_row_back(session: tuple[Studio, Session]) -> None:
    studio, tab = session
    _generate_short(studio, tab, "a person jumps")
    tab.shape_edits.edit(Shape("male", [0.5] + [0.0] * 9))
    time.sleep(2 * DEBOUNCE_S)  # the edit rests: its full motion is queued
    _settle(studio, tab)
    tab.conditions.shape_guidance.value = True
    saved_row, saved = _row(tab), tab.projects.snapshot()
    from studio.project_file import project_bytes

    data = project_bytes(saved, body_model_id="bundled")
    tab.conditions.prompt.value = "something else"
    tab.conditions.shape_guidance.value = False
    tab.row_edits.edit("Add")
    _settle(studio, tab)
    changed_row = _row(tab)
    tab.projects.open(data)
    _settle(studio, tab)
    assert _row(tab) == saved_row
    assert tab.conditions.prompt.value == "a person jumps" and tab.lineup.requested is not None
    assert tab.lineup.requested.text == "a person jumps" and tab.conditions.shape_guidance.value
    tab.row_edits.walk_history(redo=False)
    assert _row(tab) == changed_row


def test_a_closed_tab_is_offered_back_and_restores(session: tuple[Studio, Session]) -> None:
    studio, tab = session
    _generate_short(studio, tab, "a person waves")
    closed = tab.projects.closed_tab()
    assert closed is not None and closed.bodies == len(tab.lineup)
    before = _row(tab)
    tab.row_edits.edit("Add")
    _settle(studio, tab)
    tab.projects.offer(closed)
    assert tab.projects._restore_button.visible and "Restore" in tab.projects._restore_button.label
    tab.projects._restore()
    _settle(studio, tab)
    assert _row(tab) == before and not tab.projects._restore_button.visible
    tab.projects.offer(closed)  # a tab opened after it was restored is not offered it again
    assert not tab.projects._restore_button.visible
    fresh = tab.projects.closed_tab()
    assert fresh is not None
    tab.projects.offer(fresh)
    tab.projects.open(fresh.data)  # opening a project takes the offer away
    _settle(studio, tab)
    assert not tab.projects._restore_button.visible


def test_a_hostile_project_is_refused_and_the_row_stays(session: tuple[Studio, Session]) -> None:
    studio, tab = session
    before = _row(tab)
    tab.projects.open(b"PK\x03\x04 not really a zip")
    assert _row(tab) == before


def test_lying_projects_are_refused_in_the_tab_and_nothing_is_kept(
    session: tuple[Studio, Session], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Each hostile project of the file reader's table, opened in a tab: one message, the row as it was,
    and no song written to the tab's folder (5,000 songs once wrote 5,000 files)."""
    from test_hostile_files import PROJECT_CASES

    studio, tab = session
    notes: list[str] = []
    monkeypatch.setattr(tab.tab, "notify", lambda title, body, **_: notes.append(f"{title}: {body}"))
    before, kept = _row(tab), sorted(tab.tab.workdir.iterdir())
    for case, build, message in PROJECT_CASES:
        tab.projects.open(build())
        assert len(notes) == 1 and re.search(message, notes.pop()), case
        assert _row(tab) == before and sorted(tab.tab.workdir.iterdir()) == kept, case


def test_a_sweep_plots_each_measure_against_its_beta(session: tuple[Studio, Session]) -> None:
    from studio.panels.bodies_panel import beta_label

    studio, tab = session
    _short_condition(tab, "a person walks")
    tab.sweep(beta_label(0, tab.lineup.beta_names[0]), -1.0, 1.0, 3)
    _settle(studio, tab)
    panel = tab.bodies_panel
    assert panel.plot_measure.visible and panel.plot.visible != panel.plot_note.visible  # a chart or its note
    panel.plot_measure.value = "height (m)"
    assert panel.plot.visible
    xs, heights = panel.plot.data
    np.testing.assert_allclose(xs, [-1.0, 0.0, 1.0])
    assert np.all(np.diff(heights) != 0)  # β0 changes the body's height: each body measured on its own body
    for axis, values in (("x", xs), ("y", heights)):  # the scales frame the points, with a margin
        low, high = panel.plot.scales[axis]["range"]
        assert low < values.min() and values.max() < high and high - low < 2 * np.ptp(values)
    assert panel.plot_download.visible  # the PNG offered beside the chart
    panel.plot_measure.value = "beat hits"  # no body of a text motion has beat hits
    assert not panel.plot.visible and panel.plot_note.visible and "0 of these 3" in panel.plot_note.content
    assert not panel.plot_download.visible
    assert len(panel.plot.data[0]) == 3  # never an empty series: it breaks the browser's chart for good
    panel.plot_measure.value = "height (m)"
    assert panel.plot.visible and not panel.plot_note.visible
    tab.row_edits.walk_history(redo=False)
    _settle(studio, tab)
    assert tab.lineup.swept_beta is None


def test_takes_keep_each_seed_s_motion_to_go_back_to_or_show_beside(session: tuple[Studio, Session]) -> None:
    studio, tab = session
    _short_condition(tab, "a person waves")
    poses = []
    for seed in (11, 12):
        tab.conditions.seed.value = seed
        tab.generate()
        _settle(studio, tab)
        poses.append(tab.lineup.selected_body.clip.body_pose.copy())
    body = tab.lineup.selected_body
    assert [take.seed for take in body.takes[:2]] == [12, 11]
    assert "seed 11" in tab.bodies_panel.take.options[1]
    assert body.shape.summary(names=tab.lineup.beta_names) in tab.bodies_panel.take.options[1]  # the shape too
    tab.bodies_panel.take.value = tab.bodies_panel.take.options[1]
    tab.row_edits.use_take("Bring back", 1)
    np.testing.assert_array_equal(tab.lineup.selected_body.clip.body_pose, poses[0])
    number = len(body.takes) - 1
    assert tab.tab.status.content == f"Take {number} is back on body {tab.lineup.index(body.uid) + 1}."
    assert tab.bodies_panel.take.value == tab.bodies_panel.take.options[1]  # the take used stays chosen
    count = len(tab.lineup)
    tab.row_edits.use_take("Beside", 0)  # the seed-12 take beside, as a new body
    assert len(tab.lineup) == count + 1
    assert tab.tab.status.content.startswith(f"Take {len(body.takes)} stands beside the row as body {count + 1}")
    np.testing.assert_array_equal(tab.lineup.bodies[-1].clip.body_pose, poses[1])
    tab.row_edits.walk_history(redo=False)
    assert len(tab.lineup) == count


def test_an_edit_drops_the_full_motion_queued_for_the_shape_before_it(session: tuple[Studio, Session]) -> None:
    """A pause mid-drag queues a full motion; the next value makes it moot, so it never runs or shows."""
    studio, tab = session
    tab.lineup.requested = _spec()
    tab.lineup.selected = tab.lineup.bodies[0].uid
    gate = threading.Event()
    studio.jobs.submit("hold", lambda _: gate.wait(WAIT_S), owner="test", on_done=lambda _: None, on_error=print)
    edits = tab.shape_edits
    delivered = len(edits.latencies)
    paused_at, released_at = Shape("male", [0.8] + [0.0] * 9), Shape("male", [-0.6] + [0.0] * 9)
    for shape in (paused_at, released_at):
        edits.edit(shape)
        edits._debouncer.cancel()
        edits._commit()  # the first commit is the pause, the second the release
    gate.set()
    _settle(studio, tab)
    assert len(edits.latencies) == delivered + 1  # one full motion delivered: the released shape's
    np.testing.assert_allclose(
        tab.lineup.bodies[0].clip.body_pose, _expected(studio, tab, released_at, _spec().steps), atol=1e-5
    )


def test_a_gesture_ends_when_undo_or_a_pause_comes_between_edits(
    session: tuple[Studio, Session], monkeypatch: pytest.MonkeyPatch
) -> None:
    studio, tab = session
    _generate_short(studio, tab, "a person waves")
    original = _row(tab)
    body = tab.lineup.selected_body
    edits = tab.shape_edits
    edits.edit(body.shape.with_beta(2, 0.5))
    tab.row_edits.walk_history(redo=False)  # undone at once ...
    edits.edit(tab.lineup.selected_body.shape.with_beta(2, 1.0))  # ... and edited again: a new gesture
    time.sleep(2 * DEBOUNCE_S)
    _settle(studio, tab)
    tab.row_edits.walk_history(redo=False)
    _settle(studio, tab)
    assert _row(tab) == original

    monkeypatch.setattr("studio.shape_edits.GESTURE_GAP_S", 0.0)  # every edit its own gesture
    first, second = (tab.lineup.selected_body.shape.with_beta(2, value) for value in (0.3, 0.6))
    for shape in (first, second):
        edits.edit(shape)
    edits._debouncer.cancel()
    tab.row_edits.walk_history(redo=False)
    assert tab.lineup.selected_body.shape == first
    tab.row_edits.walk_history(redo=False)
    assert _row(tab) == original


def test_an_edit_of_one_body_measures_that_body_alone(
    session: tuple[Studio, Session], monkeypatch: pytest.MonkeyPatch
) -> None:
    from studio import session as session_module
    from studio.panels.bodies_panel import beta_label

    studio, tab = session
    _short_condition(tab, "a person walks")
    tab.sweep(beta_label(0, tab.lineup.beta_names[0]), -1.0, 1.0, 3)
    _settle(studio, tab)
    measured: list[object] = []
    measure = session_module.measure

    def counted(clip: object, *args: object, **kwargs: object) -> object:
        measured.append(clip)
        return measure(clip, *args, **kwargs)

    monkeypatch.setattr(session_module, "measure", counted)
    tab.lineup.selected = tab.lineup.bodies[1].uid
    tab.shape_edits.edit(tab.lineup.selected_body.shape.with_beta(3, 1.0))
    time.sleep(2 * DEBOUNCE_S)
    _settle(studio, tab)
    assert len(measured) == 1
    assert len(tab.bodies_panel.measures.content.splitlines()) >= 5  # the table still lists all three bodies
    tab.row_edits.walk_history(redo=False)
    tab.row_edits.walk_history(redo=False)
    _settle(studio, tab)


def test_shadows_start_as_the_studio_says_and_follow_the_view_toggle(monkeypatch: pytest.MonkeyPatch) -> None:
    import viser

    lit: list[tuple[bool, bool]] = []
    monkeypatch.setattr(
        viser.SceneApi,
        "configure_default_lights",
        lambda self, enabled=True, cast_shadow=True: lit.append((enabled, cast_shadow)),
    )
    studio = Studio(Odoriko.untrained(), untrained=True, port=free_port(), shadows=True)
    try:
        with bare_tab(studio) as tab:
            assert tab.viewport.panel.shadows.value
            assert lit == [(True, True)]
            tab.viewport.panel.shadows.value = False
            assert lit == [(True, True), (True, False)]
    finally:
        studio.stop()


def test_a_tab_is_lit_by_a_hemisphere_not_the_environment_map(monkeypatch: pytest.MonkeyPatch) -> None:
    """The environment map's textures held every reload in software WebGL (docs/performance.md)."""
    import viser

    maps: list[object] = []
    hemispheres: list[str] = []
    add_hemisphere = viser.SceneApi.add_light_hemisphere
    monkeypatch.setattr(
        viser.SceneApi, "configure_environment_map", lambda self, hdri="warehouse", **_: maps.append(hdri)
    )
    monkeypatch.setattr(
        viser.SceneApi,
        "add_light_hemisphere",
        lambda self, name, **options: hemispheres.append(name) or add_hemisphere(self, name, **options),
    )
    studio = Studio(Odoriko.untrained(), untrained=True, port=free_port())
    try:
        with bare_tab(studio):
            assert maps == [None]
            assert len(hemispheres) == 1
    finally:
        studio.stop()


def test_a_new_tab_shows_its_controls_only_once_every_handler_is_in_place(monkeypatch: pytest.MonkeyPatch) -> None:
    """A click that reached a control before the session behind it was built was lost (one of three first
    clicks in a new tab); the panel now stays hidden until the constructor's last step is done."""
    import viser

    import studio.session as session_module

    containers: list[object] = []
    add_tab_group, add_pinned_folder = viser.GuiApi.add_tab_group, session_module.add_pinned_folder
    monkeypatch.setattr(
        viser.GuiApi,
        "add_tab_group",
        lambda self, **options: containers.append(add_tab_group(self, **options)) or containers[-1],
    )
    monkeypatch.setattr(
        session_module,
        "add_pinned_folder",
        lambda gui, label, **options: containers.append(add_pinned_folder(gui, label, **options)) or containers[-1],
    )
    during: list[list[bool]] = []
    rebuild = Session._rebuild
    monkeypatch.setattr(
        Session, "_rebuild", lambda self: during.append([c.visible for c in containers]) or rebuild(self)
    )
    studio = Studio(Odoriko.untrained(), untrained=True, port=free_port())
    try:
        with bare_tab(studio) as tab:
            assert len(containers) == 2 and during[0] == [False, False]
            assert [c.visible for c in containers] == [True, True] and tab.controls == tuple(containers)
    finally:
        studio.stop()


def test_a_tab_opens_without_shadows_by_default(session: tuple[Studio, Session]) -> None:
    _, tab = session
    assert not tab.viewport.panel.shadows.value


def test_playing_frames_hold_while_an_edit_s_motion_is_sampled_and_resume_however_it_ends(
    session: tuple[Studio, Session], monkeypatch: pytest.MonkeyPatch
) -> None:
    studio, tab = session
    _generate_short(studio, tab, "a person walks")
    tab.viewport.play(True)
    shown: list[int] = []
    monkeypatch.setattr(tab.viewport.panel, "show_frame", lambda frame, num_frames: shown.append(frame))

    def released_edit(beta0: float) -> threading.Event:
        """A released edit whose motion waits behind a held worker; the gate lets the worker go."""
        gate = threading.Event()
        studio.jobs.submit("hold", lambda _: gate.wait(WAIT_S), owner="test", on_done=lambda _: None, on_error=print)
        tab.shape_edits.edit(tab.lineup.bodies[0].shape.with_beta(0, beta0))
        tab.shape_edits._debouncer.cancel()
        tab.shape_edits._commit()
        time.sleep(0.2)
        shown.clear()
        time.sleep(0.4)  # eight ticks of the clock
        assert shown == []
        return gate

    released_edit(1.0).set()  # delivered
    _settle(studio, tab)
    time.sleep(0.4)
    assert shown
    gate = released_edit(-1.0)
    tab.tab.cancel_all()  # cancelled before it ran
    time.sleep(0.4)
    assert shown
    gate.set()
    _settle(studio, tab)


def test_keys_play_pause_and_step_frames(session: tuple[Studio, Session]) -> None:
    """Space plays and pauses, the arrows step one frame and pause, Home goes to the first frame."""
    studio, tab = session
    _generate_short(studio, tab, "a person waves")
    keys, viewport = tab.viewport.panel.keys, tab.viewport

    def wait_for(condition: Callable[[], bool]) -> None:
        deadline = time.monotonic() + WAIT_S
        while not condition():
            assert time.monotonic() < deadline, "the key had no effect"
            time.sleep(0.02)

    viewport.play(False)
    viewport.clock.seek(5)
    trigger_command(tab, keys["arrowright"])
    wait_for(lambda: viewport.clock.frame == 6)
    trigger_command(tab, keys["arrowleft"])
    trigger_command(tab, keys["arrowleft"])
    wait_for(lambda: viewport.clock.frame == 4)
    assert not viewport.clock.playing
    trigger_command(tab, keys["space"])
    wait_for(lambda: viewport.clock.playing)
    trigger_command(tab, keys["space"])
    wait_for(lambda: not viewport.clock.playing)
    trigger_command(tab, keys["home"])
    wait_for(lambda: viewport.clock.frame == 0)


def test_in_and_out_points_set_what_plays_loops_and_exports(session: tuple[Studio, Session]) -> None:
    """I and O set the range at the current frame, Home and End go to its ends, playback loops inside it,
    the song's samples are cut to it, and an export holds its frames alone."""
    from studio.panels.export_panel import export_request

    studio, tab = session
    _short_condition(tab, "a person waves")
    tab.conditions.seconds.value = 2.0
    tab.generate()
    _settle(studio, tab)
    keys, viewport = tab.viewport.panel.keys, tab.viewport
    assert viewport.clock.range == (0, 39) and viewport.panel.range.value == (0, 39)
    viewport.play(False)
    viewport.clock.seek(10)
    trigger_command(tab, keys["I"])
    _wait(lambda: viewport.clock.range == (10, 39), what="I to set the in point")
    viewport.clock.seek(19)
    trigger_command(tab, keys["O"])
    _wait(lambda: viewport.clock.range == (10, 19), what="O to set the out point")
    assert viewport.panel.range.value == (10, 19)
    trigger_command(tab, keys["home"])
    _wait(lambda: viewport.clock.frame == 10, what="Home to go to the in point")
    trigger_command(tab, keys["end"])
    _wait(lambda: viewport.clock.frame == 19, what="End to go to the out point")
    viewport.play(True)
    seen = set()
    deadline = time.monotonic() + 1.6  # three turns of the half-second range
    while time.monotonic() < deadline:
        seen.add(viewport.clock.frame)
        time.sleep(0.01)
    viewport.play(False)
    assert min(seen) == 10 and max(seen) == 19 and len(seen) >= 8
    with tab.tab.lock:
        request = export_request(tab.lineup, body_model=tab.body_model, everyone=True, frames=viewport.clock.range)
    assert request is not None and {clip.num_frames for clip in request.clips} == {10}
    np.testing.assert_array_equal(request.clips[0].body_pose, tab.lineup.bodies[0].clip.body_pose[10:20])
    assert request.soundtrack_offset_s == pytest.approx(0.5)
    send_value(tab, viewport.panel.range, (0, 39))  # the page's slider back to the whole clip
    _wait(lambda: viewport.clock.range == (0, 39), what="the range slider")


def test_a_long_generation_lets_another_tabs_short_one_through(session: tuple[Studio, Session]) -> None:
    """Between the denoising steps of one tab's long generation the queue runs another tab's short one,
    on the same worker thread inside the model's re-entrant lock, and both deliver."""
    studio, _ = session
    model, delivered = studio.model, {}
    started = threading.Event()

    def long_job(context: JobContext) -> float:
        started.set()
        model.generate(
            text="a person walks", shapes=[Shape("female")] * 3, num_frames=600, steps=50, progress=context.step
        )
        return time.monotonic()

    def short_job(context: JobContext) -> float:
        model.generate(text="a person waves", num_frames=20, steps=2, progress=context.step)
        return time.monotonic()

    first = studio.jobs.submit(
        "long", long_job, owner="tab a", on_done=lambda t: delivered.update(long=t), on_error=print
    )
    assert started.wait(WAIT_S)
    submitted = time.monotonic()
    second = studio.jobs.submit(
        "short", short_job, owner="tab b", on_done=lambda t: delivered.update(short=t), on_error=print
    )
    assert second.wait(WAIT_S) and first.wait(WAIT_S)
    assert delivered["short"] < delivered["long"]  # it did not wait for the long one to end
    assert delivered["short"] - submitted < 2.0, delivered["short"] - submitted
