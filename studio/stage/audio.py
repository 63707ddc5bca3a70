"""Music in the browser, in step with playback, through the optional `viser-audio` package.

viser-audio's `AudioApi(server)` broadcasts to every tab; each tab here is its own session, so the studio
installs the browser runtime on one client and hands `AudioApi` a callback that queues messages on that
client's connection. Those two calls are the only private viser API the studio touches: viser has no
public per-client way to run a script. Without the package the panel says that audio is unavailable.
"""

from __future__ import annotations

import importlib.util
import logging
import threading
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import viser

if TYPE_CHECKING:
    from odoriko_core.conditions.base import EncodedCondition
    from odoriko_core.pipeline import Odoriko

logger = logging.getLogger(__name__)

AUDIO_RATE = 22050
"""Rate of the PCM sent to the browser: enough for music, a quarter of 44.1 kHz stereo on the wire."""
UNAVAILABLE_NOTE = "Audio playback not available in this browser build: install `viser-audio` to hear the music."
AVAILABLE = importlib.util.find_spec("viser_audio") is not None


class TrackLibrary:
    """The bundled songs' features and browser samples, read once (on a thread of their own, at launch) for
    every tab, so that choosing one is immediate. `get` is None until `read` has read that song."""

    def __init__(self) -> None:
        self._tracks: dict[Path, tuple[EncodedCondition, np.ndarray]] = {}
        self._lock = threading.Lock()

    def read(self, model: Odoriko, paths: Iterable[Path], *, max_seconds: float) -> None:
        for path in paths:
            samples = read_samples(path, max_seconds=max_seconds) if AVAILABLE else np.zeros(0, dtype=np.float32)
            entry = (model.encode_music(path), samples)
            with self._lock:
                self._tracks[path] = entry

    def get(self, path: Path) -> tuple[EncodedCondition, np.ndarray] | None:
        with self._lock:
            return self._tracks.get(path)


def read_samples(path: Path, *, max_seconds: float) -> np.ndarray:
    """Mono float32 samples at AUDIO_RATE, at most `max_seconds` long (soundfile, else librosa's decoders)."""
    import soundfile

    try:
        with soundfile.SoundFile(path) as handle:
            rate = handle.samplerate
            samples = handle.read(min(handle.frames, int(max_seconds * rate)), dtype="float32", always_2d=True)
        mono = samples.mean(axis=1)
    except soundfile.LibsndfileError:
        import librosa

        mono, rate = librosa.load(path, sr=None, mono=True, duration=max_seconds)
    if rate != AUDIO_RATE:
        from scipy.signal import resample_poly

        divisor = np.gcd(int(rate), AUDIO_RATE)
        mono = resample_poly(mono, AUDIO_RATE // divisor, int(rate) // divisor)
    return np.clip(np.asarray(mono, dtype=np.float32), -1.0, 1.0)


class MusicPlayer:
    """One tab's music track: load, play from an offset, pause, follow the playback speed."""

    def __init__(self, client: viser.ClientHandle) -> None:
        self._client = client
        self._api: Any = None
        self._clip: Any = None
        if AVAILABLE:
            import viser_audio
            from viser import _messages

            connection = client._websock_connection  # private: see the module docstring
            connection.queue_message(_messages.RunJavascriptMessage(viser_audio.runtime_source()))
            self._api = viser_audio.AudioApi(connection.queue_message, scene=client.scene)

    @property
    def available(self) -> bool:
        return self._api is not None

    @property
    def loaded(self) -> tuple[float, bool] | None:
        """The loaded samples' length (s) and whether the browser loops them; None when none are loaded."""
        return None if self._clip is None else (self._clip.duration, self._clip.loop)

    def load(self, samples: np.ndarray, *, loop: bool) -> None:
        """The samples of one turn of the timeline; with `loop`, the browser starts them again itself at
        their last sample. A restart sent from the server at the picture's wrap was heard ≈ 0.3 s late (issue 41)."""
        if self._api is None:
            return
        self.clear()
        self._clip = self._api.add("/music", samples, AUDIO_RATE, loop=loop)

    def set_loop(self, loop: bool) -> None:
        if self._clip is not None and self._clip.loop != loop:
            self._clip.loop = loop

    def clear(self) -> None:
        if self._clip is not None:
            self._clip.remove()
            self._clip = None

    def play(self, offset_s: float, *, speed: float) -> None:
        if self._clip is None:
            return
        if self._clip.playback_rate != speed:
            self._clip.playback_rate = speed
        if offset_s < self._clip.duration:
            self._clip.play(offset=offset_s)
        else:
            self._clip.pause()

    def pause(self) -> None:
        if self._clip is not None:
            self._clip.pause()
