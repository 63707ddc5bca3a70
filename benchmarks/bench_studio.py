"""Studio responsiveness: from a β edit in the browser to the regenerated motion reaching the scene.

A studio with the demo checkpoint runs in-process; headless chromium (software WebGL, on the same cores)
opens it, generates a prompt, then types `--edits` new β0 values into the slider's number box, waiting
for each edit's motion before the next. The session measures each edit from the server receiving the
value to the new clip's meshes being sent, debounce (0.25 s) included. The generate call alone is timed
on the same model for comparison (the studio's default of 25 steps).

    python -m benchmarks.bench_studio --edits 8
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import time

import torch

from odoriko_core.body import Shape
from odoriko_core.pipeline import Odoriko
from studio.app import Studio
from tests.test_studio_e2e import CHROMIUM, CHROMIUM_ARGS, open_tab, row, set_number, wait_until


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--edits", type=int, default=8)
    parser.add_argument("--seconds", type=float, default=5.0, help="clip duration")
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    from playwright.sync_api import sync_playwright

    model = Odoriko.from_pretrained()
    frames = round(args.seconds * 20)
    generate_s = []
    for beta in (0.0, 1.0, -1.0):
        started = time.perf_counter()
        model.generate(text="a person walks forward", shapes=[Shape("male").with_beta(0, beta)], num_frames=frames)
        generate_s.append(time.perf_counter() - started)

    running = Studio(model, untrained=False, host="127.0.0.1", port=_free_port())
    try:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            page, session = open_tab(browser, running)
            row(page, "Prompt").locator("input").fill("a person walks forward")
            set_number(page, "Duration (s)", args.seconds)
            page.get_by_role("button", name="Generate").click()
            wait_until(lambda: session.bodies[0].clip is not None and session.clock.playing, what="the motion")
            page.get_by_role("tab", name="Bodies").click()
            for edit in range(args.edits):
                before = len(session.latencies)
                set_number(page, "β0 size", round(-2.0 + 4.0 * (edit % 5) / 4, 2) + 0.1 * (edit // 5))
                wait_until(lambda before=before: len(session.latencies) > before, what=f"edit {edit}'s motion")
            latencies, steps = session.latencies[: args.edits], session.condition.steps
            browser.close()
    finally:
        running.stop()

    print(
        f"threads={args.threads} OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY', 'unset')} "
        f"frames={frames} steps={steps} edits={len(latencies)}"
    )
    print("| measurement | median (s) | min (s) | max (s) |")
    print("|---|---:|---:|---:|")
    for name, values in (("β edit → new motion in the scene", latencies), ("generate call alone", generate_s)):
        print(f"| {name} | {statistics.median(values):.2f} | {min(values):.2f} | {max(values):.2f} |")


if __name__ == "__main__":
    main()
