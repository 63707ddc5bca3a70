"""The song behind a music condition: a bundled track (read once at launch for every tab) or an upload,
encoded into beats and features on the job worker, with the samples the browser plays along."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from odoriko_core.pipeline import Odoriko
from studio.panels.condition_panel import MAX_SECONDS, ConditionPanel, MusicTrack
from studio.server.jobs import JobContext
from studio.server.markup import literal
from studio.stage.audio import MusicPlayer, TrackLibrary, read_samples
from studio.tab import Tab


class MusicInput:
    """Loads songs into the condition panel; `samples` keeps each loaded song's audio for playback."""

    def __init__(
        self, tab: Tab, *, model: Odoriko, tracks: TrackLibrary, conditions: ConditionPanel, player: MusicPlayer
    ) -> None:
        self._tab = tab
        self._model = model
        self._tracks = tracks
        self._conditions = conditions
        self._player = player
        self.samples: dict[Path, np.ndarray] = {}

    def choose(self, name: str, *, then: Callable[[MusicTrack], None] | None = None) -> None:
        """The track dropdown changed: load that song, from the launch-time library when it is bundled, and
        call `then` with it once it is loaded."""
        path = self._conditions.track_path(name)
        if path is None:
            self._conditions.set_music(None)
            return

        def work(context: JobContext) -> tuple[MusicTrack, np.ndarray]:
            encoded = self._model.encode_music(path)
            samples = read_samples(path, max_seconds=MAX_SECONDS) if self._player.available else np.zeros(0)
            return MusicTrack(name=name, path=path, encoded=encoded), samples

        def done(result: tuple[MusicTrack, np.ndarray]) -> None:
            track, samples = result
            self.samples[track.path] = samples
            self._conditions.set_music(track)
            self._tab.set_status(f"Loaded {literal(track.name)}: press **Generate** to dance to it.")
            if then is not None:
                then(track)

        bundled = self._tracks.get(path)
        if bundled is not None:
            done((MusicTrack(name=name, path=path, encoded=bundled[0]), bundled[1]))
            return
        self._tab.submit(("music", self._tab.key), work, done, f"Reading the beats of {name}")

    def upload(self, name: str, content: bytes, *, then: Callable[[MusicTrack], None] | None = None) -> Path | None:
        """Keep an uploaded song, list it and load it; its path on disk, or None when it was refused."""
        path = self._tab.keep_upload(name, content)
        if path is None:
            return None
        self._conditions.add_track(path.name, path)
        self.choose(path.name, then=then)
        return path
