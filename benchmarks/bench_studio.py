"""Studio responsiveness: from a β edit in the browser to the regenerated motion reaching the scene.

A studio with the demo checkpoint runs in-process; headless chromium (software WebGL, on the same cores)
opens it, generates a prompt, then types `--edits` new β0 values into the slider's number box, waiting
for each edit's motion before the next. The session measures each edit from the server receiving the
value to the new clip's meshes being sent, debounce (0.25 s) included. The generate call alone is timed
on the same model for comparison (the studio's default of 25 steps). With `--screenshot`, a three-body
β0 sweep (−2, 0, +2) is then generated and the page saved there (the README's picture).

    python -m benchmarks.bench_studio --edits 8 --screenshot docs/images/studio_readme_three_bodies.png
"""

from __future__ import annotations

import argparse
import os
import resource
import socket
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import torch

from odoriko_core.body import Shape
from odoriko_core.pipeline import Odoriko
from studio.app import Studio
from tests.test_studio_e2e import CHROMIUM, CHROMIUM_ARGS, open_tab, pause_at, row, set_number, wait_until


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--edits", type=int, default=8)
    parser.add_argument("--seconds", type=float, default=5.0, help="clip duration")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--screenshot", type=Path, default=None, help="save the page with a three-body sweep here")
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
            wait_until(
                lambda: session.lineup.bodies[0].clip is not None and session.viewport.clock.playing, what="the motion"
            )
            page.get_by_role("tab", name="Bodies").click()
            for edit in range(args.edits):
                before = len(session.shape_edits.latencies)
                set_number(page, "β0 size", round(-2.0 + 4.0 * (edit % 5) / 4, 2) + 0.1 * (edit // 5))
                wait_until(
                    lambda before=before: len(session.shape_edits.latencies) > before, what=f"edit {edit}'s motion"
                )
            latencies, steps = session.shape_edits.latencies[: args.edits], session.condition.steps
            tab_open, reload = _second_tab(browser, running, page)
            if args.screenshot is not None:
                page.get_by_text("View", exact=True).click()  # "In place": the walkers stay side by side
                row(page, "In place").locator("input[type=checkbox]").check()
                page.get_by_text("Sweep", exact=True).click()
                page.get_by_role("button", name="Generate sweep").click()
                wait_until(
                    lambda: len(session.lineup.bodies) == 3 and all(b.clip is not None for b in session.lineup.bodies),
                    what="the sweep",
                )
                pause_at(page, session, frames // 2)
                for close in page.locator(".mantine-Notification-root button").all():  # e.g. the WebGL warning
                    close.click()
                page.mouse.move(10, 790)  # no tooltip in the picture
                page.wait_for_timeout(500)
                page.screenshot(path=str(args.screenshot))
            browser.close()
    finally:
        running.stop()

    print(
        f"threads={args.threads} OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY', 'unset')} "
        f"frames={frames} steps={steps} edits={len(latencies)}"
    )
    print("| measurement | median (s) | min (s) | max (s) |")
    print("|---|---:|---:|---:|")
    rows = (
        ("β edit → new motion in the scene", latencies),
        ("generate call alone", generate_s),
        ("a new tab usable while another generates", [tab_open]),
        ("that tab reloaded", [reload]),
    )
    for name, values in rows:
        print(f"| {name} | {statistics.median(values):.2f} | {min(values):.2f} | {max(values):.2f} |")
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    print(f"\npeak memory of the studio process (model, two tabs, the benchmark's own calls): {peak:.2f} GiB")


def _second_tab(browser, running: Studio, first) -> tuple[float, float]:  # noqa: ANN001 - Playwright objects
    """Seconds until a second tab shows its body and answers, while the first tab's Generate runs; then
    until that tab, reloaded, does so again."""
    first.get_by_role("tab", name="Condition").click()
    first.get_by_role("button", name="Generate").click()
    page = browser.new_context(viewport={"width": 1280, "height": 800}).new_page()

    def usable(action: Callable[[], object]) -> float:
        before = set(running.sessions)
        started = time.perf_counter()
        action()
        page.get_by_role("button", name="Generate").wait_for(timeout=120_000)
        wait_until(lambda: set(running.sessions) - before, what="the tab's session")
        return time.perf_counter() - started

    tab_open = usable(lambda: page.goto(running.url))
    reload = usable(page.reload)
    page.context.close()
    return tab_open, reload


if __name__ == "__main__":
    main()
