"""Playback of one tab's bodies in lock-step: a clock thread, the transport controls and the beat strip."""

from __future__ import annotations

import html
import logging
import threading
import time
from collections.abc import Callable, Sequence

import viser

from odoriko_core.conditions.base import ConditionInputError
from odoriko_core.motion import MOTION_FPS
from studio.server.bounds import check_within, on_choice, shown

logger = logging.getLogger(__name__)
TICK_S = 1.0 / MOTION_FPS
SPEEDS = ("0.25×", "0.5×", "1×", "1.5×", "2×")


class Clock:
    """Timeline position in frames, advanced by wall-clock time so ticks never drift.

    `on_frame()` runs on the clock's thread whenever the frame changes while playing, and on seeks. It
    carries no frame number: the handler reads `frame` itself once it holds its own lock, so a delivery that
    waited behind a slow one (a tick racing a seek) paints the latest frame, never the one it was sent for.
    """

    def __init__(
        self,
        on_frame: Callable[[], None],
        *,
        on_end: Callable[[], None] | None = None,
    ) -> None:
        self._on_frame = on_frame
        self._on_end = on_end
        self._lock = threading.Lock()
        self._num_frames = 1
        self._range = (0, 0)
        """The in and out frames (both shown): what plays, loops and exports."""
        self._frame = 0
        self._playing = False
        self._speed = 1.0
        self._loop = True
        self._anchor_time = time.monotonic()
        self._anchor_frame = 0.0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="studio-clock", daemon=True)
        self._thread.start()

    @property
    def frame(self) -> int:
        return self._frame

    @property
    def playing(self) -> bool:
        return self._playing

    @property
    def speed(self) -> float:
        return self._speed

    @property
    def seconds(self) -> float:
        return self._frame / MOTION_FPS

    @property
    def range(self) -> tuple[int, int]:
        return self._range

    def set_length(self, num_frames: int) -> None:
        """A timeline of another length plays whole again (its in and out points at its ends)."""
        with self._lock:
            num_frames = max(1, int(num_frames))
            if num_frames != self._num_frames:
                self._num_frames, self._range = num_frames, (0, num_frames - 1)
            if self._frame >= self._num_frames:
                self._rebase(0)
        self._on_frame()

    def set_range(self, start: int, stop: int) -> None:
        """Play, loop (and export) frames `start` to `stop`; a playhead outside goes to `start`."""
        with self._lock:
            stop = min(max(int(stop), 0), self._num_frames - 1)
            self._range = (min(max(int(start), 0), stop), stop)
            if not self._range[0] <= self._frame <= self._range[1]:
                self._rebase(self._range[0])
        self._on_frame()

    def play(self) -> None:
        with self._lock:
            start, stop = self._range
            if not start <= self._frame < stop or (self._frame >= stop and not self._loop):
                self._rebase(start)
            else:
                self._rebase(self._frame)
            self._playing = True

    def pause(self) -> None:
        with self._lock:
            self._playing = False

    def seek(self, frame: int) -> None:
        with self._lock:
            self._rebase(min(max(int(frame), 0), self._num_frames - 1))
        self._on_frame()

    def set_speed(self, speed: float) -> None:
        with self._lock:
            self._rebase(self._frame)
            self._speed = speed

    def set_loop(self, loop: bool) -> None:
        self._loop = loop

    def close(self) -> None:
        self._stop.set()

    def _rebase(self, frame: int) -> None:
        self._frame = frame
        self._anchor_frame = float(frame)
        self._anchor_time = time.monotonic()

    def _advance(self) -> tuple[int, bool]:
        """The frame now, and whether playback just ended. Holds the lock."""
        position = self._anchor_frame + (time.monotonic() - self._anchor_time) * MOTION_FPS * self._speed
        start, stop = self._range
        if position < stop + 1:
            return int(position), False
        if self._loop and stop > start:
            self._rebase(start)
            return start, False
        self._playing = False
        return stop, True

    def _run(self) -> None:
        while not self._stop.wait(TICK_S / 2):
            try:
                self._tick()
            except Exception:  # one frame that fails to draw must not end the tab's playback for good
                logger.exception("a playback tick failed")

    def _tick(self) -> None:
        with self._lock:
            if not self._playing:
                return
            frame, ended = self._advance()
            changed = frame != self._frame
            self._frame = frame
        if ended and self._on_end is not None:
            self._on_end()
        if changed:
            self._on_frame()


def beat_strip_html(*, num_frames: int, beat_frames: Sequence[int], frame: int, tempo_bpm: float | None) -> str:
    """An SVG strip under the scrubber: one tick per musical beat and the playhead."""
    width = 100.0

    def x(value: float) -> float:
        return width * value / max(num_frames - 1, 1)

    shown = [beat for beat in beat_frames if 0 <= beat < num_frames]  # the clip's beats, not the song's
    ticks = "".join(
        f'<line x1="{x(beat):.2f}" x2="{x(beat):.2f}" y1="2" y2="14" stroke="#e76f51" stroke-width="0.6"/>'
        for beat in shown
    )
    playhead = f'<line x1="{x(frame):.2f}" x2="{x(frame):.2f}" y1="0" y2="16" stroke="#222" stroke-width="0.8"/>'
    caption = f"{len(shown)} beats · {tempo_bpm:.0f} BPM" if tempo_bpm else f"{len(shown)} beats"
    return (
        '<div style="padding:0 0.6em 0.4em 0.6em;font-size:0.75em;color:#666">'
        f'<svg viewBox="0 0 {width} 16" preserveAspectRatio="none" style="width:100%;height:16px;'
        f'background:#f4f1ec;border-radius:3px">{ticks}{playhead}</svg>{html.escape(caption)}</div>'
    )


class PlaybackPanel:
    """Play/pause, scrubber, speed, loop and overlay toggles; the beat strip when music drives the motion.
    The transport goes into `pinned`, the folder that stays at the top of the panel."""

    def __init__(
        self,
        gui: viser.GuiApi,
        *,
        pinned: viser.GuiFolderHandle,
        on_play: Callable[[bool], None],
        on_seek: Callable[[int], None],
        on_range: Callable[[int, int], None],
        on_speed: Callable[[float], None],
        on_loop: Callable[[bool], None],
        on_view: Callable[[], None],
        on_shadows: Callable[[bool], None],
        on_frame_camera: Callable[[], None],
        on_refused: Callable[[str], None],
        views: Sequence[str],
        shadows: bool,
    ) -> None:
        """`on_refused` gets the message when a value arrives that no control could have sent."""
        self._beats: tuple[Sequence[int], float | None] | None = None
        with pinned:  # the transport stays in view while the panel scrolls
            self.play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY, hint="Play or pause all bodies")
            self.scrubber = gui.add_slider(
                "Frame", min=0, max=1, step=1, initial_value=0, hint="Scrub the timeline (20 frames per second)"
            )
            self.range = gui.add_multi_slider(
                "In / out",
                min=0,
                max=1,
                step=1,
                initial_value=(0, 1),
                hint="The frames that play, loop and export (keys I and O set them at the current frame)",
            )
            self.beat_strip = gui.add_html("", visible=False)
            self.time = gui.add_markdown("No motion yet: generate one.")
        self.audio_note = gui.add_markdown("", visible=False)
        with gui.add_folder("View", expand_by_default=False):
            self.speed = gui.add_dropdown(
                "Speed", SPEEDS, initial_value="1×", hint="Playback speed (music follows, with its pitch)"
            )
            self.loop = gui.add_checkbox("Loop", True)
            self.in_place = gui.add_checkbox(
                "In place", False, hint="Keep every body in its lane: hide the root's travel over the floor"
            )
            self.skeleton = gui.add_checkbox("Skeleton", False, hint="Draw the joints and bones over each body")
            self.trajectory = gui.add_checkbox("Root path", False, hint="Draw each body's pelvis path on the floor")
            self.shadows = gui.add_checkbox(
                "Shadows",
                shadows,
                hint="Shadows on the floor: four drawing passes a frame instead of one, slow without a GPU",
            )
            self.camera = gui.add_dropdown(
                "Camera",
                tuple(views),
                initial_value=views[0],
                hint="Frame every place the bodies reach, look along an axis, or follow the row as it travels",
            )
            self.narrow = gui.add_checkbox(
                "Near-orthographic",
                False,
                hint="A 5° lens from far away: sizes barely change with depth, for measuring against the grid",
            )
            self.frame_camera = gui.add_button(
                "Frame bodies", icon=viser.Icon.FOCUS_CENTERED, hint="Point the camera at the bodies again"
            )
        # Keys (viser's command palette hotkeys, not taken while a text box has the focus): space plays and
        # pauses, the arrows step one frame (pausing), Home and End go to the in and out points, I and O set
        # them at the current frame.
        self.keys = {
            "space": gui.add_command("Play or pause", description="All bodies", hotkey="space"),
            "arrowleft": gui.add_command("Previous frame", description="Pauses", hotkey="arrowleft"),
            "arrowright": gui.add_command("Next frame", description="Pauses", hotkey="arrowright"),
            "home": gui.add_command("In point", description="The first frame that plays", hotkey="home"),
            "end": gui.add_command("Out point", description="The last frame that plays", hotkey="end"),
            "I": gui.add_command("Set the in point", description="At the current frame", hotkey="I"),
            "O": gui.add_command("Set the out point", description="At the current frame", hotkey="O"),
        }

        def step(delta: int) -> None:
            if self.scrubber.disabled:
                return
            on_play(False)
            on_seek(min(max(int(self.scrubber.value) + delta, 0), int(self.scrubber.max)))

        self.keys["space"].on_trigger(lambda _: None if self.play.disabled else on_play(self.play.label == "Play"))
        self.keys["arrowleft"].on_trigger(lambda _: step(-1))
        self.keys["arrowright"].on_trigger(lambda _: step(1))

        def set_range(start: int, stop: int) -> None:
            if not self.scrubber.disabled and start < stop:
                self.range.value = (start, stop)
                on_range(start, stop)

        def range_sent(_: viser.GuiEvent) -> None:
            try:
                start, stop = (int(check_within(self.range, value, "In / out")) for value in self.range.value)
                if start > stop:
                    raise ValueError
            except (ConditionInputError, TypeError, ValueError):
                on_refused(f"In / out must be two frames from 0 to {self.range.max:g}, got {shown(self.range.value)}")
                return
            on_range(start, stop)

        def current() -> int:
            return int(self.scrubber.value)

        self.keys["home"].on_trigger(lambda _: None if self.scrubber.disabled else on_seek(self.range.value[0]))
        self.keys["end"].on_trigger(lambda _: None if self.scrubber.disabled else on_seek(self.range.value[1]))
        self.keys["I"].on_trigger(lambda _: set_range(current(), self.range.value[1]))
        self.keys["O"].on_trigger(lambda _: set_range(self.range.value[0], current()))
        self.range.on_update(lambda event: range_sent(event) if event.client is not None else None)
        self.play.on_click(lambda _: on_play(self.play.label == "Play"))
        self.scrubber.on_update(lambda event: on_seek(int(self.scrubber.value)) if event.client is not None else None)
        on_choice(self.speed, "Speed", lambda speed: on_speed(float(speed.rstrip("×"))), refused=on_refused)
        self.loop.on_update(lambda _: on_loop(self.loop.value))
        for toggle in (self.in_place, self.skeleton, self.trajectory):
            toggle.on_update(lambda _: on_view())
        self.shadows.on_update(lambda _: on_shadows(self.shadows.value))
        self.frame_camera.on_click(lambda _: on_frame_camera())
        on_choice(self.camera, "Camera", lambda _: on_frame_camera(), refused=on_refused, from_client_only=True)
        self.narrow.on_update(lambda event: on_frame_camera() if event.client is not None else None)

    def set_playing(self, playing: bool) -> None:
        self.play.label = "Pause" if playing else "Play"
        self.play.icon = viser.Icon.PLAYER_PAUSE if playing else viser.Icon.PLAYER_PLAY

    def set_length(self, num_frames: int) -> None:
        """A one-frame timeline is the standing pose before anything is generated: nothing to play."""
        last = max(num_frames - 1, 1)
        if self.scrubber.max != last:
            self.scrubber.max = self.range.max = last
            self.range.value = (0, last)
        empty = num_frames <= 1
        self.play.disabled = self.scrubber.disabled = self.range.disabled = empty
        if empty:
            self.time.content = "No motion yet: generate one."

    def set_beats(self, beats: tuple[Sequence[int], float | None] | None, *, num_frames: int) -> None:
        self._beats = beats
        if beats is not None:
            self.beat_strip.content = beat_strip_html(
                num_frames=num_frames, beat_frames=beats[0], frame=0, tempo_bpm=beats[1]
            )
        self.beat_strip.visible = beats is not None

    def resync(self, frame: int) -> None:
        """Send the scrubber's value again. Playback updates still in flight when the user types or drags
        can land after the user's value, leaving the control showing a frame the clock is not at; viser
        only sends changed values, so the value is stepped away and back."""
        self.scrubber.value = frame + 1 if frame + 1 <= self.scrubber.max else frame - 1
        self.scrubber.value = frame

    def show_frame(self, frame: int, num_frames: int) -> None:
        self.scrubber.value = frame
        self.time.content = f"{frame / MOTION_FPS:.1f} s / {num_frames / MOTION_FPS:.1f} s · frame {frame}"
        if self._beats is not None:
            beat_frames, tempo = self._beats
            self.beat_strip.content = beat_strip_html(
                num_frames=num_frames, beat_frames=beat_frames, frame=frame, tempo_bpm=tempo
            )

    def set_audio_note(self, text: str | None) -> None:
        self.audio_note.content = text or ""
        self.audio_note.visible = bool(text)
