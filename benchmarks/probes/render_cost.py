"""What a studio page costs the browser to draw, shadows on and off: the CPU of Chromium's GPU process
(where SwiftShader draws every page's WebGL), the page's frame rate (requestAnimationFrame) and the
WebGL render passes per second (each clears its target once: a shadow map, the frame itself), with one
body standing, one playing and six playing. Both settings in one page, alternated; `--viewport` sizes
the page.

    OMP_WAIT_POLICY=PASSIVE python -m benchmarks.probes.render_cost --repeats 2 [--viewport 640x400]
"""

from __future__ import annotations

import argparse
import os
import time

from playwright.sync_api import Page, sync_playwright

from benchmarks.bench_studio import FRAME_RATE_JS, _six_bodies
from odoriko_core.pipeline import Odoriko
from studio.server.app import Studio
from studio.session import Session
from tests.test_studio_e2e import CHROMIUM, CHROMIUM_ARGS, open_tab, wait_until

# Counts the render passes: three.js clears its target once per pass (a shadow map, the frame itself).
COUNT_CLEARS_JS = """() => {
    window.__odorikoClears = 0;
    const clear = WebGL2RenderingContext.prototype.clear;
    WebGL2RenderingContext.prototype.clear = function (...args) {
        window.__odorikoClears++;
        return clear.apply(this, args);
    };
}"""


def gpu_process_ticks() -> int:
    """CPU clock ticks of every Chromium GPU process on the machine (utime + stime)."""
    ticks = 0
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            command = open(f"/proc/{pid}/cmdline").read().replace("\0", " ")  # noqa: PTH123
            stat = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()  # noqa: PTH123
        except OSError:
            continue
        if "--type=gpu-process" in command:
            ticks += int(stat[11]) + int(stat[12])
    return ticks


def measure(page: Page, *, seconds: float) -> tuple[float, float, float]:
    """GPU-process CPU seconds per second, the page's frames per second, render passes per second."""
    clears, ticks, started = page.evaluate("window.__odorikoClears"), gpu_process_ticks(), time.perf_counter()
    fps = float(page.evaluate(FRAME_RATE_JS))  # three seconds of requestAnimationFrame
    time.sleep(max(seconds - 3.0, 0.0))
    elapsed = time.perf_counter() - started
    cpu = (gpu_process_ticks() - ticks) / os.sysconf("SC_CLK_TCK") / elapsed
    passes = (page.evaluate("window.__odorikoClears") - clears) / elapsed
    return cpu, fps, passes


def _one_body(session: Session, *, seconds: float) -> None:
    """One body walking, as Generate makes it, and wait until it plays."""
    session.conditions.prompt.value = "a person walks forward"
    session.conditions.seconds.value = seconds
    session.generate()
    wait_until(lambda: session.lineup.bodies[0].clip is not None and session.viewport.clock.playing, what="motion")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=2, help="off/on pairs per scene")
    parser.add_argument("--seconds", type=float, default=6.0, help="measuring window")
    parser.add_argument("--viewport", default="1280x800", help="the page's size, WIDTHxHEIGHT")
    args = parser.parse_args()
    width, height = (int(side) for side in args.viewport.split("x"))
    running = Studio(Odoriko.from_pretrained(), untrained=False, port=0)
    try:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            page, session = open_tab(browser, running, viewport={"width": width, "height": height})
            page.evaluate(COUNT_CLEARS_JS)
            print("| scene | shadows | GPU process (CPU s/s) | page frames /s | WebGL render passes /s |")
            print("|---|---|---:|---:|---:|", flush=True)
            for scene in ("one body standing", "one body playing", "six bodies playing"):
                if scene == "one body playing":
                    _one_body(session, seconds=5.0)
                if scene == "six bodies playing":
                    _six_bodies(session, seconds=5.0)
                    wait_until(lambda: session.viewport.clock.playing, what="playback")
                for _ in range(args.repeats):
                    for shadows in (False, True):
                        session.viewport.panel.shadows.value = shadows
                        time.sleep(1.0)
                        cpu, fps, passes = measure(page, seconds=args.seconds)
                        setting = "on" if shadows else "off"
                        print(f"| {scene} | {setting} | {cpu:.2f} | {fps:.1f} | {passes:.1f} |", flush=True)
            browser.close()
    finally:
        running.stop()


if __name__ == "__main__":
    main()
