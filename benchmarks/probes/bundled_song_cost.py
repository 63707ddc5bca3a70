"""How long the bundled songs take to be ready: the time from a studio starting (in a fresh process) to
its first and last bundled song being ready, read from the precomputed store, against the same songs
analysed afresh by librosa (the first analysis of a process also imports librosa's submodules and loads
numba's cached kernels).

    OMP_WAIT_POLICY=PASSIVE python -m benchmarks.probes.bundled_song_cost
"""

from __future__ import annotations

import time

from odoriko_core.conditions import MusicEncoder
from odoriko_core.pipeline import Odoriko
from studio.panels.condition_panel import demo_tracks
from studio.server.app import Studio
from tests.studio_clients import free_port


def main() -> None:
    songs = list(demo_tracks().values())
    model = Odoriko.from_pretrained()
    start = time.perf_counter()
    running = Studio(model, untrained=False, port=free_port())  # the first music encode of this process
    try:
        while running.tracks.get(songs[0]) is None:
            time.sleep(0.02)
        first = time.perf_counter() - start
        while not all(running.tracks.get(song) is not None for song in songs):
            time.sleep(0.02)
        every = time.perf_counter() - start
    finally:
        running.stop()
    print(f"studio started → first song ready {first:.2f} s, all {len(songs)} {every:.2f} s", flush=True)
    for order, song in enumerate(songs[:2]):
        start = time.perf_counter()
        MusicEncoder().encode(song)  # no store: librosa's analysis
        when = "first of the process" if order == 0 else "next"
        print(f"the same song analysed afresh ({when}): {song.name} {time.perf_counter() - start:.2f} s")


if __name__ == "__main__":
    main()
