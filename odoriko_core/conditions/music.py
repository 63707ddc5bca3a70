"""Music → EDGE's 35-d librosa baseline features plus the beat phase, at the motion frame rate.

The paper uses Jukebox features, which are not obtainable here (5B parameters); EDGE's own baseline is
the replacement: onset envelope (1), 20 MFCC (20), 12 chroma CENS (12), onset-peak one-hot (1) and beat
one-hot (1). Two channels are added, cos and sin of 2π·φ(t), where the beat phase φ counts beats and
runs linearly between the tracked beat times. A beat one-hot says where a beat is only on that frame,
so to know how far a frame is into its beat the network must attend to the flags around it; the demo
generator trained for 4,200 steps without learning that, and danced half a beat off the music. The
phase puts the answer on every frame, which is what choreography is a function of.

Audio is resampled to 20480 Hz and analysed with a hop of 1024 samples, so that one analysis frame is
exactly one 20 fps motion frame; frame t is centred at t / 20 s. A crop is cut from the whole file's
features rather than analysed alone: the beat tracker's tempo is global, and a crop of a slow song
analysed on its own can come out at half the tempo the whole song gets (two of the eight bundled songs
do), which would hand the model a beat phase that training, which reads whole songs, never showed it.
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path

import numpy as np
import torch

from odoriko_core.conditions.base import ConditionInputError, EncodedCondition
from odoriko_core.conditions.precomputed_music import PrecomputedMusic, StoredMusic, frame_peaks
from odoriko_core.io import MAX_AUDIO_CHANNELS, MAX_AUDIO_RATE
from odoriko_core.motion.clip import MOTION_FPS

SAMPLE_RATE = 20480
HOP_LENGTH = 1024
# Tempo and beat times come from a 4x finer onset envelope: at 20 fps the tempo estimate is quantised to
# beat periods of whole 50 ms frames (9 frames = 133 BPM, 10 = 120), too coarse for a dance metric.
_BEAT_HOP_LENGTH = HOP_LENGTH // 4
N_MFCC = 20
N_CHROMA = 12
FEATURE_DIM = 1 + N_MFCC + N_CHROMA + 1 + 1 + 2
_SILENCE = 1e-4  # peak amplitude below -80 dBFS: nothing to dance to

assert SAMPLE_RATE / HOP_LENGTH == MOTION_FPS


def _too_long(name: str, duration: float, limit: float) -> str:
    return f"{name} is {duration:.0f} s long; at most {limit:.0f} s are accepted: crop it."


def _crop_frames(total: int, offset_s: float, duration_s: float | None, name: str) -> slice:
    """The 20 fps frames [start, stop) of a crop of a `total`-frame file; the offset rounds to a frame."""
    if not math.isfinite(offset_s) or offset_s < 0:
        raise ConditionInputError(f"The start offset for {name} must be a non-negative number, got {offset_s} s.")
    if duration_s is not None and not (math.isfinite(duration_s) and duration_s > 0):
        raise ConditionInputError(f"The duration for {name} must be a positive number, got {duration_s} s.")
    start = round(offset_s * MOTION_FPS)
    if start >= total:
        raise ConditionInputError(
            f"The start offset {offset_s:.2f} s is past the end of {name} ({total / MOTION_FPS:.2f} s long)."
        )
    stop = total if duration_s is None else min(total, start + round(duration_s * MOTION_FPS))
    return slice(start, stop)


_BLOCK_FRAMES = 1 << 16
# Up to this many samples (ten minutes of 48 kHz stereo, 230 MB) a file is decoded in one read; beyond it,
# block by block. One read is needed for mp3: libsndfile's mp3 decoding differs when read in pieces.
_WHOLE_READ_SAMPLES = 600 * 48_000 * 2


def load_audio(path: str | os.PathLike[str], *, max_duration_s: float | None = None) -> tuple[np.ndarray, int]:
    """Mono samples (N,) float32 and their rate, read with libsndfile (wav, flac, ogg, mp3, aiff, …).

    The header is checked before anything is decoded: a file longer than `max_duration_s`, or with more
    channels or a higher rate than any music, is refused. A large file (many channels, a high rate) is then
    decoded block by block and mixed down as it comes, so memory holds one mono track.
    """
    import soundfile

    path = Path(path)
    name = path.name
    if not path.is_file():
        raise ConditionInputError(f"The audio file {name} does not exist.")
    try:
        with soundfile.SoundFile(path) as audio:
            if audio.frames == 0:
                raise ConditionInputError(f"{name} has no audio samples.")
            if not 0 < audio.samplerate <= MAX_AUDIO_RATE or not 0 < audio.channels <= MAX_AUDIO_CHANNELS:
                raise ConditionInputError(
                    f"{name} has {audio.channels} channels at {audio.samplerate} Hz; music has at most "
                    f"{MAX_AUDIO_CHANNELS} channels at {MAX_AUDIO_RATE} Hz."
                )
            duration = audio.frames / audio.samplerate
            if max_duration_s is not None and duration > max_duration_s:
                raise ConditionInputError(_too_long(name, duration, max_duration_s))
            if audio.frames * audio.channels <= _WHOLE_READ_SAMPLES:
                return audio.read(dtype="float32", always_2d=True).mean(axis=1), audio.samplerate
            mono = np.empty(audio.frames, dtype=np.float32)
            filled = 0
            for block in audio.blocks(blocksize=_BLOCK_FRAMES, dtype="float32", always_2d=True):
                mono[filled : filled + len(block)] = block.mean(axis=1)
                filled += len(block)
            return mono[:filled], audio.samplerate
    except soundfile.LibsndfileError as error:
        raise ConditionInputError(
            f"Cannot read the audio file {name}: {error.error_string.rstrip('.')}. Use wav, flac, ogg or mp3."
        ) from error


class MusicEncoder:
    """Audio → `EncodedCondition` with (T, 37) features at 20 fps, T = duration × 20, an all-True mask,
    the temporal mean as the global feature, and `extras` holding beat frames, beat times and tempo.

    `precomputed` holds files analysed ahead of time (the bundled songs): a file found there by its bytes
    is not analysed again."""

    modality = "music"
    token_dim = FEATURE_DIM
    global_dim = FEATURE_DIM

    def __init__(
        self,
        *,
        min_duration_s: float = 1.0,
        max_duration_s: float = 600.0,
        precomputed: PrecomputedMusic | None = None,
    ) -> None:
        if not 1.0 / MOTION_FPS <= min_duration_s <= max_duration_s:
            raise ValueError(f"need 1/{MOTION_FPS:g} s <= min_duration_s <= max_duration_s")
        self.min_duration_s = min_duration_s
        self.max_duration_s = max_duration_s
        self.precomputed = precomputed

    def encode(
        self, path: str | os.PathLike[str], /, *, offset_s: float = 0.0, duration_s: float | None = None
    ) -> EncodedCondition:
        """Features of the file, optionally of the `duration_s` seconds starting at `offset_s` (rounded to
        a frame): the whole file is analysed and the crop's frames cut from it, so a crop has exactly the
        numbers the whole track has at those frames."""
        name = Path(path).name
        stored = self.analyse(path)
        whole = stored.encoded
        if offset_s == 0.0 and duration_s is None:
            return whole
        frames = _crop_frames(whole.length, offset_s, duration_s, name)
        if (frames.stop - frames.start) / MOTION_FPS < self.min_duration_s:
            raise ConditionInputError(
                f"The crop of {name} is {(frames.stop - frames.start) / MOTION_FPS:.2f} s long; at least "
                f"{self.min_duration_s:.1f} s of music is needed."
            )
        if stored.peaks[frames].max() < _SILENCE:
            raise ConditionInputError(f"The crop of {name} is silent.")
        return _frames_of(whole, frames)

    def analyse(self, path: str | os.PathLike[str], /) -> StoredMusic:
        """The whole file's features and each frame's peak amplitude, from `precomputed` when it has them."""
        name = Path(path).name
        stored = self.precomputed.lookup(path) if self.precomputed is not None and Path(path).is_file() else None
        if stored is None:
            samples, sample_rate = load_audio(path, max_duration_s=self.max_duration_s)
            whole = self.encode_waveform(samples, sample_rate, name=name)
            return StoredMusic(encoded=whole, peaks=frame_peaks(samples, sample_rate, whole.length))
        duration = stored.encoded.extras["duration_s"]
        if duration > self.max_duration_s:
            raise ConditionInputError(_too_long(name, duration, self.max_duration_s))
        if duration < self.min_duration_s:
            raise ConditionInputError(
                f"{name} is {duration:.2f} s long; at least {self.min_duration_s:.1f} s of music is needed."
            )
        extras = {**stored.encoded.extras, "source": name}
        return StoredMusic(encoded=dataclasses.replace(stored.encoded, extras=extras), peaks=stored.peaks)

    def encode_waveform(self, samples: np.ndarray, sample_rate: int, /, *, name: str = "the audio") -> EncodedCondition:
        """Features of samples shaped (N,) or (N, channels), soundfile's layout."""
        import librosa

        samples = np.asarray(samples, dtype=np.float32)
        if samples.ndim not in (1, 2) or samples.size == 0:
            raise ConditionInputError(f"{name} has no audio samples (shape {samples.shape}).")
        if not np.all(np.isfinite(samples)):
            raise ConditionInputError(f"{name} contains NaN or infinite samples.")
        if sample_rate <= 0:
            raise ConditionInputError(f"{name} has an invalid sample rate {sample_rate}.")
        mono = samples if samples.ndim == 1 else samples.mean(axis=1)
        duration = mono.shape[0] / sample_rate
        if duration < self.min_duration_s:
            raise ConditionInputError(
                f"{name} is {duration:.2f} s long; at least {self.min_duration_s:.1f} s of music is needed."
            )
        if duration > self.max_duration_s:
            raise ConditionInputError(_too_long(name, duration, self.max_duration_s))
        if np.max(np.abs(mono)) < _SILENCE:
            raise ConditionInputError(f"{name} is silent.")
        if sample_rate != SAMPLE_RATE:
            mono = librosa.resample(mono, orig_sr=sample_rate, target_sr=SAMPLE_RATE)
        return _edge_features(np.ascontiguousarray(mono, dtype=np.float32), name=name)


def beat_frames_of(times_s: np.ndarray) -> np.ndarray:
    """The 20 fps frame nearest to each beat time, ties rounded half to even. Beat times lie on the
    tracker's grid of quarter frames, so a quarter of them fall exactly between two frames; snapping to
    that grid first keeps float error from deciding which way they go."""
    grid = HOP_LENGTH // _BEAT_HOP_LENGTH  # tracker steps per frame
    return np.round(np.round(np.asarray(times_s, dtype=np.float64) * MOTION_FPS * grid) / grid).astype(np.int64)


def _frames_of(encoded: EncodedCondition, frames: slice) -> EncodedCondition:
    """`encoded` cut to `frames`, its beat and onset lists shifted to match."""
    tokens = encoded.tokens[frames]
    extras = dict(encoded.extras)
    for key in ("beat_frames", "onset_frames"):
        listed = extras[key]
        kept = listed[(listed >= frames.start) & (listed < frames.stop)] - frames.start
        kept.setflags(write=False)
        extras[key] = kept
    times = extras["beat_times_s"]
    beat_frames = beat_frames_of(times)
    times = times[(beat_frames >= frames.start) & (beat_frames < frames.stop)] - frames.start / MOTION_FPS
    times.setflags(write=False)
    extras.update(beat_times_s=times, duration_s=(frames.stop - frames.start) / MOTION_FPS)
    return dataclasses.replace(
        encoded, tokens=tokens, mask=encoded.mask[frames], global_feature=tokens.mean(dim=0), extras=extras
    )


def beat_phase(num_frames: int, beat_times_s: np.ndarray) -> np.ndarray:
    """φ(t) at frame times t / 20 s: the beat count, linear between beat times and extrapolated at their
    mean period beyond them."""
    if beat_times_s.shape[0] < 2:
        raise ValueError("the beat phase needs at least two beats")
    times = np.arange(num_frames) / MOTION_FPS
    period = float(np.mean(np.diff(beat_times_s)))
    count = np.arange(beat_times_s.shape[0], dtype=np.float64)
    inside = np.interp(times, beat_times_s, count)
    before = (times - beat_times_s[0]) / period
    after = count[-1] + (times - beat_times_s[-1]) / period
    return np.where(times < beat_times_s[0], before, np.where(times > beat_times_s[-1], after, inside))


def _edge_features(y: np.ndarray, *, name: str) -> EncodedCondition:
    """EDGE's baseline feature recipe on mono samples at SAMPLE_RATE."""
    import librosa

    n_frames = y.shape[0] // HOP_LENGTH
    envelope = librosa.onset.onset_strength(y=y, sr=SAMPLE_RATE, hop_length=HOP_LENGTH)
    mfcc = librosa.feature.mfcc(y=y, sr=SAMPLE_RATE, n_mfcc=N_MFCC, hop_length=HOP_LENGTH)
    chroma = librosa.feature.chroma_cens(y=y, sr=SAMPLE_RATE, hop_length=HOP_LENGTH, n_chroma=N_CHROMA)
    onset_frames = librosa.onset.onset_detect(onset_envelope=envelope, sr=SAMPLE_RATE, hop_length=HOP_LENGTH)

    fine_envelope = librosa.onset.onset_strength(y=y, sr=SAMPLE_RATE, hop_length=_BEAT_HOP_LENGTH)
    tempo, beat_times = librosa.beat.beat_track(
        onset_envelope=fine_envelope,
        sr=SAMPLE_RATE,
        hop_length=_BEAT_HOP_LENGTH,
        tightness=100,
        units="time",
    )
    frames = beat_frames_of(beat_times)
    beat_times = beat_times[frames < n_frames]
    beat_frames = np.unique(frames[frames < n_frames])
    if beat_times.shape[0] >= 4:  # a line through the tracked beats is finer than the tempogram's lag grid
        tempo = 60.0 / np.polyfit(np.arange(beat_times.shape[0]), beat_times, 1)[0]

    onset_frames = onset_frames[onset_frames < n_frames].astype(np.int64)
    peak_onehot = np.zeros(n_frames, dtype=np.float32)
    peak_onehot[onset_frames] = 1.0
    beat_onehot = np.zeros(n_frames, dtype=np.float32)
    beat_onehot[beat_frames] = 1.0
    phase_channels = np.zeros((n_frames, 2))  # fewer than two beats: no tempo to follow
    if beat_times.shape[0] >= 2:
        phase = 2.0 * np.pi * beat_phase(n_frames, beat_times)
        phase_channels = np.stack([np.cos(phase), np.sin(phase)], axis=1)
    features = np.concatenate(
        [
            envelope[:n_frames, None],
            mfcc.T[:n_frames],
            chroma.T[:n_frames],
            peak_onehot[:, None],
            beat_onehot[:, None],
            phase_channels,
        ],
        axis=1,
    ).astype(np.float32)
    tokens = torch.from_numpy(features)
    for array in (onset_frames, beat_frames, beat_times):
        array.setflags(write=False)
    return EncodedCondition(
        modality="music",
        tokens=tokens,
        mask=torch.ones(n_frames, dtype=torch.bool),
        global_feature=tokens.mean(dim=0),
        frame_rate=MOTION_FPS,
        extras={
            "source": name,
            "duration_s": y.shape[0] / SAMPLE_RATE,
            "tempo_bpm": float(np.atleast_1d(tempo)[0]),
            "beat_frames": beat_frames,
            "beat_times_s": beat_times,
            "onset_frames": onset_frames,
        },
    )
