"""A soak of the studio: generations across three tabs with song uploads and exports mixed in, then the
server's memory growth after a warm-up and whether every tab still answers (issue 40).

The tabs are bare WebSocket clients (`tests.studio_clients.bare_tab`): the server's whole per-tab cost
(bodies, meshes, messages) without a browser's software WebGL. Each generation is one tab's Generate of
its row of two bodies; every tenth is followed by an export of that row (npz, BVH, GLB in turn), every
twenty-fifth by an upload of a bundled song, which the tab then loads.

    python -m benchmarks.soak_studio --generations 200

Prints the resident memory (VmRSS) after the warm-up and at the end, the growth between them, and each
tab's answer to one last generation.
"""

from __future__ import annotations

import argparse
import contextlib
import time
from collections.abc import Callable
from pathlib import Path

import torch

from odoriko_core.pipeline import Odoriko
from studio.panels.condition_panel import demo_tracks
from studio.panels.export_panel import ExportChoice, export_request, submit_export
from studio.server.app import Studio
from studio.session import Session
from tests.studio_clients import bare_tab, free_port, text_spec

PROMPTS = ("a person walks forward", "a person jumps in place", "a person waves with the right hand")
FORMATS = ("npz", "bvh", "glb")
TIMEOUT_S = 120.0


def resident_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS in /proc/self/status")


def wait_until(condition: Callable[[], bool], what: str) -> None:
    deadline = time.monotonic() + TIMEOUT_S
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError(f"{what} did not happen within {TIMEOUT_S:g} s")
        time.sleep(0.02)


def generate(session: Session, prompt: str, *, frames: int, steps: int) -> None:
    """One Generate of the tab's row, waited for until every body shows the new motion."""
    with session.tab.lock:
        bodies = list(session.lineup.bodies)
        before = [body.clip for body in bodies]
        session._submit_motion(text_spec(prompt, num_frames=frames, steps=steps), bodies, whole=True)
    wait_until(
        lambda: all(body.clip is not None and body.clip is not old for body, old in zip(bodies, before, strict=True)),
        what=f"the motion of {prompt!r}",
    )


def export(session: Session, format: str) -> None:
    """The row's export, waited for until the tab reports it."""
    with session.tab.lock:
        request = export_request(session.lineup, body_model=session.body_model, everyone=True)
    assert request is not None
    choice = ExportChoice(format=format, size=(320, 240))
    submit_export(session.tab, request, choice=choice, beta_names=session.lineup.beta_names)
    wait_until(lambda: session.tab.status.content.startswith("Exported"), what=f"the {format} export")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--generations", type=int, default=200)
    parser.add_argument("--warm-up", type=int, default=30, help="generations before the first reading")
    parser.add_argument("--frames", type=int, default=80)
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    songs = list(demo_tracks().values())
    running = Studio(Odoriko.from_pretrained(), untrained=False, port=free_port())
    started = time.perf_counter()
    try:
        with contextlib.ExitStack() as tabs:
            sessions = [tabs.enter_context(bare_tab(running)) for _ in range(3)]
            for session in sessions:
                with session.tab.lock:
                    session.lineup.add(session.lineup.selected_body.shape)
                    session._rebuild()
            warm = None
            for number in range(args.generations):
                session = sessions[number % 3]
                generate(session, PROMPTS[number % len(PROMPTS)], frames=args.frames, steps=args.steps)
                if number % 10 == 9:
                    export(session, FORMATS[(number // 10) % len(FORMATS)])
                if number % 25 == 24:
                    song = songs[(number // 25) % len(songs)]
                    session.songs.upload(f"upload_{number}{song.suffix}", song.read_bytes())
                if number + 1 == args.warm_up:
                    warm = resident_mb()
                    print(f"after {args.warm_up} generations (warm-up): {warm:.0f} MB", flush=True)
            end = resident_mb()
            answers = []
            for index, session in enumerate(sessions):
                asked = time.perf_counter()
                generate(session, PROMPTS[0], frames=args.frames, steps=args.steps)
                answers.append(f"tab {index + 1}: {time.perf_counter() - asked:.1f} s")
    finally:
        running.stop()
    assert warm is not None
    print(
        f"after {args.generations} generations: {end:.0f} MB; growth since the warm-up "
        f"{100 * (end - warm) / warm:+.1f} %; {args.generations // 10} exports, {args.generations // 25} uploads, "
        f"{time.perf_counter() - started:.0f} s in all"
    )
    print("one more generation per tab: " + ", ".join(answers))


if __name__ == "__main__":
    main()
