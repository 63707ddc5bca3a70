"""A tab's projects: saved to a `.odoriko` file, opened from one, and offered back after a reload.

The file format is `project_file.py`'s. Opening replaces the row (Undo brings the old one back) and
fills the condition panel; once the project's song is loaded, the session generates under it again.
Opening is all or nothing: the file is read and every value checked before anything changes, and a row
whose scene cannot be built is taken back, so a failure is one message and the tab as it was.
A tab that closes leaves its project with the studio (`ClosedTab`), so a reloaded tab can restore it.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import viser

from odoriko_core.conditions.base import ConditionInputError
from odoriko_core.io import safe_filename
from odoriko_core.pipeline import Odoriko
from studio.lineup import Lineup
from studio.music_input import MusicInput
from studio.panels.condition_panel import ConditionPanel
from studio.project_file import (
    SUFFIX,
    Project,
    ProjectBody,
    ProjectError,
    project_bytes,
    read_project,
    song_member,
)
from studio.server.jobs import JobContext
from studio.server.markup import literal
from studio.server.uploads import save_upload
from studio.tab import Tab

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class ClosedTab:
    """The project of the tab that closed last, as file bytes; offered to new tabs until one restores it."""

    data: bytes
    bodies: int
    restored: threading.Event = field(default_factory=threading.Event, compare=False, repr=False)


class Projects:
    """Save, open and restore for one tab. `restore_button` is the session's, placed near the top."""

    def __init__(
        self,
        tab: Tab,
        *,
        model: Odoriko,
        lineup: Lineup,
        conditions: ConditionPanel,
        songs: MusicInput,
        restore_button: viser.GuiButtonHandle,
        on_replaced: Callable[[], None],
        on_taken_back: Callable[[], None],
        on_resumed: Callable[[bool], None],
    ) -> None:
        """`on_replaced` shows an opened row (scene, lists, measures) and may raise; `on_taken_back` shows
        the row again after the lineup took it back."""
        self._tab = tab
        self._body_model_id = model.body("neutral").body_model_id
        self._lineup = lineup
        self._conditions = conditions
        self._songs = songs
        self._on_replaced = on_replaced
        self._on_taken_back = on_taken_back
        self._on_resumed = on_resumed
        self._restore_button = restore_button
        self._closed_tab: ClosedTab | None = None
        restore_button.on_click(lambda _: self._restore())

    def snapshot(self) -> Project:
        """The tab as a project: its bodies and clips, the panel's condition and the songs they use."""
        songs: dict[str, bytes] = {}

        def keep(path: Path | None) -> str | None:
            if path is None or not path.is_file():
                return None
            name = song_member(path.name)
            songs.setdefault(name, path.read_bytes())
            return name

        with self._tab.lock:
            bodies = tuple(
                ProjectBody(
                    shape=body.shape,
                    color=body.color,
                    noise_seed=body.noise_seed,
                    made_from=body.made_from,
                    male_probability=body.male_probability,
                    clip=body.clip,
                    song=keep(body.soundtrack),
                    source_keypoints=body.source_keypoints,
                )
                for body in self._lineup.bodies
            )
            music = self._conditions.music
            condition = self._conditions.values(song=keep(music.path if music is not None else None))
            selected = self._lineup.index(self._lineup.selected)
        return Project(bodies=bodies, selected=selected, condition=condition, songs=songs)

    def closed_tab(self) -> ClosedTab | None:
        """What this tab leaves behind when it closes: its project, if any body has a motion."""
        if all(body.clip is None for body in self._lineup.bodies):
            return None
        data = project_bytes(self.snapshot(), body_model_id=self._body_model_id)
        return ClosedTab(data=data, bodies=len(self._lineup))

    def offer(self, closed: ClosedTab | None) -> None:
        """Show the Restore button for the tab that closed last (a reload of this one, most likely)."""
        if closed is not None and closed.restored.is_set():  # another tab has taken it back already
            closed = None
        self._closed_tab = closed
        if closed is not None:
            plural = "y" if closed.bodies == 1 else "ies"
            self._restore_button.label = f"Restore the last closed tab ({closed.bodies} bod{plural})"
        self._restore_button.visible = closed is not None

    def save(self) -> None:
        def work(context: JobContext) -> bytes:
            return project_bytes(self.snapshot(), body_model_id=self._body_model_id)

        with self._tab.lock:  # named after what the row was made from, as the exports are
            made_from = self._lineup.origin(self._lineup.bodies) or "odoriko"
        name = safe_filename(f"{made_from} project")

        def done(data: bytes) -> None:
            self._tab.client.send_file_download(f"{name}{SUFFIX}", data, save_immediately=True)
            self._tab.set_status(f"Saved the project as {literal(name + SUFFIX)} ({len(data) / 1024:.0f} KiB).")

        self._tab.submit(("project", self._tab.key), work, done, "Saving the project")

    def open(self, data: bytes, *, name: str = "a project") -> None:
        """Replace the row by a project's (Undo brings the row back); its condition fills the panel. Any
        failure is one message, and the row, the scene, the panel and the status stay as they were."""
        try:
            project = read_project(data)
            if project.condition is not None:
                self._conditions.check_values(project.condition)
            paths = self._keep_songs(project.songs)
        except Exception as error:  # whatever a file does to a reader, the tab gets one message
            self._refuse(error)
            return
        with self._tab.lock:
            self._lineup.remember(f"Open {name}")
            self._lineup.replace_all([saved.shape for saved in project.bodies])
            for body, saved in zip(self._lineup.bodies, project.bodies, strict=True):
                body.color, body.noise_seed, body.clip = saved.color, saved.noise_seed, saved.clip
                body.made_from, body.male_probability = saved.made_from, saved.male_probability
                body.soundtrack = paths.get(saved.song) if saved.song else None
                body.source_keypoints = saved.source_keypoints
            self._lineup.selected = self._lineup.bodies[project.selected].uid
            try:
                self._on_replaced()
            except Exception as error:  # the row it could not show is taken back whole
                self._lineup.take_back()
                self._on_taken_back()
                _discard(paths)
                self._refuse(error)
                return
            self._tab.jobs.cancel(lambda key: self._tab.owns(key, "motion", "body", "draft"))
        if project.condition is not None:
            self._conditions.show_values(project.condition)
        count = len(project.bodies)

        self._closed_tab = None  # the row is replaced: restoring a closed tab's now would replace it again
        self._restore_button.visible = False

        def resume() -> None:
            self._on_resumed(project.condition is not None)
            self._tab.set_status(f"Opened a project of {count} bod{'y' if count == 1 else 'ies'}.")

        song = project.condition.song if project.condition is not None else None
        bundled = self._conditions.track_path(song) if song is not None else None
        if song is not None and bundled is not None and bundled.read_bytes() == project.songs[song]:
            self._songs.choose(song, then=lambda track: resume())  # a bundled song: read once at launch
        elif song is not None and paths.get(song) is not None:
            self._conditions.add_track(song, paths[song])
            self._songs.choose(song, then=lambda track: resume())
        else:
            self._conditions.set_music(None)
            resume()

    def _keep_songs(self, songs: dict[str, bytes]) -> dict[str, Path]:
        """The project's songs in the tab's folder; one that cannot be kept refuses the whole project."""
        paths: dict[str, Path] = {}
        for name, content in songs.items():
            try:
                paths[name] = save_upload(self._tab.workdir, name, content)
            except BaseException:
                _discard(paths)
                raise
        return paths

    def _refuse(self, error: BaseException) -> None:
        """One message for a project that did not open: the reader's own sentence, or, for an error no
        reader words (a bug, memory), its kind, with the details in the server log."""
        if isinstance(error, ProjectError | ConditionInputError | ValueError):
            self._tab.notify("Cannot open the project", str(error))
            return
        logger.error("opening a project failed", exc_info=error)
        self._tab.notify(
            "Cannot open the project",
            f"The file could not be read ({type(error).__name__}); the server log has details. Nothing changed.",
        )

    def _restore(self) -> None:
        closed, self._closed_tab = self._closed_tab, None
        self._restore_button.visible = False
        if closed is not None:
            self.open(closed.data)
            closed.restored.set()  # offered to no other tab


def _discard(paths: dict[str, Path]) -> None:
    """Remove the songs kept for a project that did not open."""
    for path in paths.values():
        path.unlink(missing_ok=True)
