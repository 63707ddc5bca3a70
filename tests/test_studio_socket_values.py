"""Values no control could have sent, over a real tab's socket: each is refused with one message in that tab,
and the tab stays as it was (the row, the control, the status, the playback)."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from studio_clients import bare_tab, send_value, untrained_studio

import studio.session as session_module
import studio.stage.viewport as viewport_module
from studio.server.app import Studio
from studio.session import Session

WAIT_S = 10.0


@pytest.fixture(scope="module")
def studio() -> Iterator[Studio]:
    with untrained_studio() as running:
        yield running


@pytest.fixture
def tab(studio: Studio) -> Iterator[Session]:
    with bare_tab(studio) as session:
        yield session


class Messages:
    """The notifications a tab shows, as (title, body), as they arrive."""

    def __init__(self, session: Session, monkeypatch: pytest.MonkeyPatch) -> None:
        self.shown: list[tuple[str, str]] = []
        self._arrived = threading.Event()
        notify = session.tab.notify

        def record(title: str, body: str, **options: Any) -> None:
            self.shown.append((title, body))
            self._arrived.set()
            notify(title, body, **options)

        monkeypatch.setattr(session.tab, "notify", record)

    def wait(self) -> list[tuple[str, str]]:
        """The messages once the first has come, and a moment more for any that would follow it."""
        self._arrived.wait(WAIT_S)
        time.sleep(0.2)
        return self.shown


def _row(session: Session) -> tuple:
    """What a refusal must leave as it was: the row's bodies and shapes, the status line, the panels' choices
    and the playback speed."""
    panel = session.viewport.panel
    return (
        tuple((body.uid, body.shape) for body in session.lineup.bodies),
        session.lineup.selected,
        session.tab.status.content,
        session.conditions.mode.value,
        session.conditions.prompt.value,
        session.conditions.track.value,
        session.conditions.sampler.value,
        session.export_panel.format.value,
        session.export_panel.video_size.value,
        session.export_panel.frame_rate.value,
        panel.speed.value,
        panel.camera.value,
        session.viewport.clock.speed,
        session.bodies_panel.plot_measure.value,
        session.bodies_panel.sweep_axis.value,
        session.bodies_panel.body.value,
        session.bodies_panel.take.value,
    )


SOCKET_CASES: list[tuple[str, Callable[[Session], Any], object, str]] = [
    ("speed -1000×", lambda s: s.viewport.panel.speed, "-1000×", "Speed must be one of"),
    ("speed 0×", lambda s: s.viewport.panel.speed, "0×", "Speed must be one of"),
    ("speed 1e308×", lambda s: s.viewport.panel.speed, "1e308×", "Speed must be one of"),
    ("camera Explode", lambda s: s.viewport.panel.camera, "Explode", "Camera must be one of"),
    ("format exe", lambda s: s.export_panel.format, "exe", "Format must be one of"),
    ("video size 99999x99999", lambda s: s.export_panel.video_size, "99999x99999", "Video size must be one of"),
    ("frame rate 1e9 fps", lambda s: s.export_panel.frame_rate, "1e9 fps", "Frame rate must be one of"),
    ("row Explode", lambda s: s.bodies_panel.edit, "Explode", "Row must be one of"),
    ("preset Giant", lambda s: s.bodies_panel.preset, "Giant", "Preset must be one of"),
    ("shape tool Explode", lambda s: s.bodies_panel.tools, "Explode", "Shape must be one of"),
    ("take action Explode", lambda s: s.bodies_panel.take_action, "Explode", "Use take must be one of"),
    ("plot height", lambda s: s.bodies_panel.plot_measure, "height", "Plot must be one of"),
    ("sweep along β99", lambda s: s.bodies_panel.sweep_axis, "β99", "Along must be one of"),
    ("mode dance", lambda s: s.conditions.mode, "dance", "Mode must be one of"),
    ("example not listed", lambda s: s.conditions.example, "x" * 100_000, "Examples must be one of"),
    ("track outside the list", lambda s: s.conditions.track, "../../etc/passwd", "Track must be one of"),
    ("sampler euler", lambda s: s.conditions.sampler, "euler", "Sampler must be one of"),
    ("selected body 7", lambda s: s.bodies_panel.body, "7", "Selected must be one of"),
    ("take not listed", lambda s: s.bodies_panel.take, "take 99", "Take must be one of"),
]


@pytest.mark.parametrize(("case", "control", "value", "message"), SOCKET_CASES, ids=[c[0] for c in SOCKET_CASES])
def test_a_value_outside_a_controls_options_is_refused_and_changes_nothing(
    tab: Session,
    monkeypatch: pytest.MonkeyPatch,
    case: str,
    control: Callable[[Session], Any],
    value: object,
    message: str,
) -> None:
    messages = Messages(tab, monkeypatch)
    before = _row(tab)
    send_value(tab, control(tab), value)
    shown = messages.wait()
    assert len(shown) == 1 and message in shown[0][1] and len(shown[0][1]) < 400, shown
    assert _row(tab) == before
    assert tab.viewport.clock._thread.is_alive()


def test_playback_still_runs_after_a_refused_speed(tab: Session, monkeypatch: pytest.MonkeyPatch) -> None:
    """'-1000×' used to reach the clock, whose thread then died on a negative frame: the tab never played again."""
    messages = Messages(tab, monkeypatch)
    with tab.tab.lock:
        tab.viewport.clock.set_length(40)
    send_value(tab, tab.viewport.panel.speed, "-1000×")
    assert messages.wait()
    send_value(tab, tab.viewport.panel.speed, "2×")
    deadline = time.monotonic() + WAIT_S
    while tab.viewport.clock.speed != 2.0 and time.monotonic() < deadline:
        time.sleep(0.05)
    tab.viewport.clock.play()
    time.sleep(0.5)
    assert tab.viewport.clock.speed == 2.0 and 0 < tab.viewport.clock.frame < 40
    assert tab.viewport.clock._thread.is_alive()
    tab.viewport.clock.pause()


@pytest.mark.parametrize(
    ("control", "value", "message"),
    [("seed", 1e30, "Seed must be a number from 0 to"), ("smoothing", 1e9, "Smoothing")],
    ids=["seed 1e30", "smoothing 1e9"],
)
def test_an_estimate_under_a_seed_no_control_allows_is_refused_before_a_job(
    tab: Session, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, control: str, value: float, message: str
) -> None:
    messages = Messages(tab, monkeypatch)
    submitted: list[object] = []
    monkeypatch.setattr(tab.tab, "submit", lambda *args, **kwargs: submitted.append(args))
    keypoints = tmp_path / "person.npy"
    np.save(keypoints, np.random.default_rng(0).uniform(0, 500, (30, 18, 3)))
    tab.conditions.set_pose_source(keypoints, "ready")
    send_value(tab, getattr(tab.conditions, control), value)
    deadline = time.monotonic() + WAIT_S
    while getattr(tab.conditions, control).value != value and time.monotonic() < deadline:
        time.sleep(0.05)
    tab.poses.estimate()
    shown = messages.wait()
    assert len(shown) == 1 and message in shown[0][1], shown
    assert submitted == []


def _raise(*_: Any, **__: Any) -> Any:
    raise RuntimeError("a bug no check foresaw")


UNFORESEEN_CASES: list[tuple[str, Callable[[Session], Any], Callable[[Session], tuple[object, str]]]] = [
    ("Generate", lambda s: s.conditions.generate, lambda s: (session_module, "noise_for")),
    ("Download selected body", lambda s: s.export_panel.selected, lambda s: (session_module, "export_request")),
    ("Row Add", lambda s: s.bodies_panel.edit, lambda s: (s.lineup, "add")),
    ("Generate sweep", lambda s: s.bodies_panel.sweep, lambda s: (s.bodies_panel, "sweep_shapes")),
    ("Frame bodies", lambda s: s.viewport.panel.frame_camera, lambda s: (viewport_module, "view_pose")),
]


@pytest.mark.parametrize(("case", "control", "target"), UNFORESEEN_CASES, ids=[c[0] for c in UNFORESEEN_CASES])
def test_an_error_no_check_foresaw_is_one_message_in_the_tab(
    tab: Session,
    monkeypatch: pytest.MonkeyPatch,
    case: str,
    control: Callable[[Session], Any],
    target: Callable[[Session], tuple[object, str]],
) -> None:
    """Today's bugs are tomorrow's: a handler that raises tells its tab instead of only the server log."""
    messages = Messages(tab, monkeypatch)
    monkeypatch.setattr(*target(tab), _raise)
    send_value(tab, control(tab), "Add" if case == "Row Add" else True)
    shown = messages.wait()
    assert len(shown) == 1 and "RuntimeError" in shown[0][1], shown


def test_a_frame_that_fails_to_draw_does_not_stop_the_clock() -> None:
    from studio.stage.playback import Clock

    drawn: list[int] = []

    def draw() -> None:
        drawn.append(clock.frame)
        if len(drawn) == 2:
            raise IndexError("a frame past a clip's end")

    clock = Clock(draw)
    clock.set_length(1000)  # draws frame 0
    clock.play()
    time.sleep(1.0)  # 20 frames a second: the second draw fails, the rest must follow
    alive = clock._thread.is_alive()
    clock.close()
    assert alive and len(drawn) > 5, drawn
