"""The precomputed music store: the bundled songs' shipped features equal a fresh analysis, and a file
read through a store gives what the encoder computes without one, crops and refusals included."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import soundfile
import torch

from odoriko_core.conditions import ConditionInputError, MusicEncoder, precomputed_music
from odoriko_core.conditions.precomputed_music import BUNDLED, PrecomputedMusic, bundled, frame_peaks, write
from odoriko_core.data.corpus.music import catalogue
from odoriko_core.pipeline import Odoriko

FEATURE_RTOL = 1e-5
"""A fresh analysis on other CPU kernels (FFT, BLAS, numpy's SIMD loops) against the stored features,
relative to each feature's largest magnitude in the song: librosa computes the features in float32 and
an MFCC carries the rounding of its frame's largest terms, so a coefficient near zero can be thousands of
its own ulps off while no feature moved by more than 6.1e-7 of its range (5 float32 epsilons; measured
against the shipped store with numpy's AVX-512 and with its AVX2 loops, on AMD EPYC). 1e-5 is 84
epsilons."""


def _assert_same(stored: object, fresh: object) -> None:
    assert stored.tokens.shape == fresh.tokens.shape and stored.tokens.dtype == fresh.tokens.dtype
    scale = torch.maximum(stored.tokens.abs().amax(dim=0), fresh.tokens.abs().amax(dim=0))
    error = (stored.tokens - fresh.tokens).abs().amax(dim=0)
    worst = int(torch.argmax(error / scale.clamp_min(torch.finfo(scale.dtype).tiny)))
    assert torch.all(error <= FEATURE_RTOL * scale), f"feature {worst}: {error[worst]:.3g} of {scale[worst]:.3g}"
    for name in ("beat_frames", "onset_frames"):
        assert stored.extras[name].tolist() == fresh.extras[name].tolist(), name
    np.testing.assert_allclose(stored.extras["beat_times_s"], fresh.extras["beat_times_s"], atol=1e-9)
    assert stored.extras["tempo_bpm"] == pytest.approx(fresh.extras["tempo_bpm"])
    assert stored.extras["duration_s"] == pytest.approx(fresh.extras["duration_s"])
    assert stored.extras["source"] == fresh.extras["source"]


def test_every_bundled_song_is_stored_as_a_fresh_analysis_finds_it() -> None:
    """What the studio and the evaluation read instead of librosa: rebuild with write_catalogue() when
    this fails after a change to the music features or the songs."""
    store = PrecomputedMusic.read(BUNDLED)
    assert len(store.entries) == len(catalogue())
    fresh = MusicEncoder()
    for track in catalogue():
        stored = store.lookup(track.path)
        assert stored is not None, f"{track.path.name} is not in {BUNDLED.name}"
        _assert_same(stored.encoded, fresh.encode(track.path))


def _song(folder: Path) -> Path:
    """Four seconds of clicks at 120 BPM, silent from 1.1 s to 3 s, at 44.1 kHz."""
    rate = 44100
    samples = np.zeros(4 * rate, dtype=np.float32)
    burst = np.random.default_rng(0).standard_normal(1000).astype(np.float32) * np.exp(-np.arange(1000) / 200)
    for start in np.arange(0.0, 4.0, 0.5):
        if not 1.5 <= start < 3.0:
            index = int(start * rate)
            samples[index : index + 1000] += 0.8 * burst.astype(np.float32)
    path = folder / "clicks.wav"
    soundfile.write(path, samples, rate)
    return path


def test_a_stored_file_reads_as_a_fresh_analysis_does(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = _song(tmp_path)
    fresh = MusicEncoder()
    store_file = write({path: fresh.analyse(path)}, tmp_path / "store.safetensors")
    stored = MusicEncoder(precomputed=PrecomputedMusic.read(store_file))
    assert stored.precomputed.lookup(path) is not None
    _assert_same(stored.encode(path), fresh.encode(path))
    cropped = stored.encode(path, offset_s=0.5, duration_s=2.5)
    _assert_same(cropped, fresh.encode(path, offset_s=0.5, duration_s=2.5))
    assert cropped.tokens.shape[0] == 50
    for encoder in (stored, fresh):  # the silent stretch is refused alike, from the stored peaks or the samples
        with pytest.raises(ConditionInputError, match="crop of clicks.wav is silent"):
            encoder.encode(path, offset_s=1.6, duration_s=1.2)
        with pytest.raises(ConditionInputError, match="past the end"):
            encoder.encode(path, offset_s=9.0)
    with pytest.raises(ConditionInputError, match="at most 2 s are accepted"):
        MusicEncoder(max_duration_s=2.0, precomputed=stored.precomputed).encode(path)
    renamed = tmp_path / "renamed.wav"
    renamed.write_bytes(path.read_bytes())
    assert stored.encode(renamed).extras["source"] == "renamed.wav"  # the same bytes under another name

    edited, rate = soundfile.read(path, dtype="float32")
    soundfile.write(path, edited * 0.5, rate)  # other bytes: analysed afresh, not the stored numbers
    assert stored.precomputed.lookup(path) is None
    assert torch.allclose(stored.encode(path).tokens[:, 1:21], fresh.encode(path).tokens[:, 1:21])
    longer = tmp_path / "longer.wav"
    soundfile.write(longer, np.concatenate([edited, edited]), rate)
    monkeypatch.setattr(precomputed_music, "file_digest", lambda _: pytest.fail("a file of no stored size is hashed"))
    assert stored.precomputed.lookup(longer) is None


def test_frame_peaks_bound_each_frame_as_a_crop_is_cut() -> None:
    samples = np.zeros(22050, dtype=np.float32)  # 1 s at 22.05 kHz: frames of 1102.5 samples
    samples[1102] = -0.5  # frame 0 ends at round(1102.5) = 1102 (half to even): this is frame 1's
    samples[2205] = 0.25  # frame 2's first sample
    peaks = frame_peaks(samples, 22050, 20)
    assert peaks[:3].tolist() == [0.0, 0.5, 0.25] and peaks[3:].max() == 0.0


def test_the_model_reads_the_bundled_songs_from_the_store() -> None:
    assert Odoriko.untrained().music_encoder.precomputed is bundled()
    assert bundled().lookup(catalogue()[0].path) is not None
    assert PrecomputedMusic.read(BUNDLED.with_name("missing.safetensors")).entries == {}
