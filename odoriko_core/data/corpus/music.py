"""The bundled dance music: a catalogue of tracks with the beats the music encoder finds in them.

Beats come from `MusicEncoder` (librosa's beat tracker at 20 fps frames), the same analysis the model
sees, and are stored in `assets/audio/tracks.json` so a corpus does not depend on the librosa version
installed at build time; `tests/test_corpus.py` re-derives them (slow). `write_catalogue` rebuilds the
file after tracks change, and with it the tracks' precomputed features (`conditions.precomputed_music`).
The tracks' BPM labels come from their source (see PROVENANCE.md); librosa often reports double time on
slow tracks, and the dance then accents every other beat.
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from odoriko_core.conditions import precomputed_music
from odoriko_core.conditions.music import MusicEncoder
from odoriko_core.conditions.precomputed_music import StoredMusic
from odoriko_core.io import atomic_path

AUDIO_DIR = Path(__file__).resolve().parents[3] / "assets" / "audio"
CATALOGUE = AUDIO_DIR / "tracks.json"

# Source BPM labels (LICENSE-MUSIC of immich-memories-music 0.1.0).
LABEL_BPM = {
    "calm_acoustic_1": 68,
    "nostalgic_acoustic_1": 78,
    "tender_acoustic_1": 90,
    "tender_electronic_1": 99,
    "happy_acoustic_1": 110,
    "happy_electronic_1": 123,
    "energetic_acoustic_1": 132,
    "energetic_electronic_2": 150,
}


@dataclass(frozen=True)
class Track:
    track_id: str
    path: Path
    label_bpm: float
    librosa_bpm: float
    frames: int  # 20 fps frames of audio
    beat_frames: np.ndarray  # every beat librosa finds

    def dance_beats(self) -> np.ndarray:
        """The beats a dancer accents: librosa's, or every other one when librosa counts double time."""
        ratio = self.librosa_bpm / self.label_bpm
        if abs(ratio - 2.0) < 0.25:
            return self.beat_frames[::2]
        return self.beat_frames


def analyse(path: Path) -> tuple[dict[str, object], StoredMusic]:
    """Run the music encoder on one file, afresh: its catalogue entry (tempo, frame count and beat
    frames) and the features the studio and the evaluation read instead of analysing it again."""
    stored = MusicEncoder().analyse(path)
    encoded = stored.encoded
    entry = {
        "file": path.name,
        "librosa_bpm": round(float(encoded.extras["tempo_bpm"]), 3),
        "frames": int(encoded.tokens.shape[0]),
        "beat_frames": [int(b) for b in encoded.extras["beat_frames"]],
    }
    return entry, stored


def write_catalogue() -> Path:
    """Re-analyse every bundled track; rewrite tracks.json (sorted, stable formatting) and the tracks'
    precomputed features."""
    import librosa

    tracks, features = {}, {}
    for track_id in sorted(LABEL_BPM):
        path = AUDIO_DIR / f"{track_id}.ogg"
        entry, features[path] = analyse(path)
        entry["label_bpm"] = LABEL_BPM[track_id]
        tracks[track_id] = entry
    document = {
        "analysis": f"odoriko_core.conditions.music.MusicEncoder, librosa {librosa.__version__}",
        "tracks": tracks,
    }
    with atomic_path(CATALOGUE) as staging:
        staging.write_text(json.dumps(document, indent=1, sort_keys=True) + "\n")
    precomputed_music.write(features, precomputed_music.BUNDLED)
    return CATALOGUE


@functools.lru_cache(maxsize=1)
def catalogue() -> tuple[Track, ...]:
    document = json.loads(CATALOGUE.read_text())
    return tuple(
        Track(
            track_id=track_id,
            path=AUDIO_DIR / entry["file"],
            label_bpm=float(entry["label_bpm"]),
            librosa_bpm=float(entry["librosa_bpm"]),
            frames=int(entry["frames"]),
            beat_frames=np.asarray(entry["beat_frames"], dtype=np.int64),
        )
        for track_id, entry in sorted(document["tracks"].items())
    )


def track(track_id: str) -> Track:
    for candidate in catalogue():
        if candidate.track_id == track_id:
            return candidate
    raise KeyError(f"no bundled track {track_id!r}")
