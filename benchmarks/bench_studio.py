"""Studio responsiveness, in headless Chromium against a studio with the demo checkpoint, in-process.

- **β edit**: `--edits` new β0 values typed into the slider's box (a release: one value, no drag), each
  timed twice: by the session, from the server receiving the value to the new clip's meshes being sent
  (debounce, 0.25 s, included), and in the page, by `performance.now()` from Enter going down to the
  status line reporting the new motion (it is sent after the meshes). The generate call alone is timed
  on the same model.
- **Tabs**: a second tab opened while the first generates, until its panel answers; then its reload. Twice:
  with the first page drawing beside it (two windows side by side), and with the first page behind it,
  its requestAnimationFrame held as Chromium holds it for a tab that is not in front (headless Chromium
  draws every page, so the benchmark holds it itself).
- **Six bodies playing**: `--tabs` tabs each with a six-body sweep (all but one opened by a bare WebSocket
  client: a second software-WebGL page on two cores starves the first); in the browser's, the WebSocket bytes
  the page receives per played frame (bone transforms, labels and the timeline; no vertices), and the
  browser's frame rate (requestAnimationFrame) while it plays.
- **Memory**: the studio process's resident memory with those tabs open, and its peak.

Each figure is printed as soon as it is measured.

With `--screenshot`, a three-body β0 sweep (−2, 0, +2) is generated and the page saved there (the
README's picture).

    python -m benchmarks.bench_studio --edits 8 --screenshot docs/images/studio_readme_three_bodies.png
"""

from __future__ import annotations

import argparse
import contextlib
import os
import resource
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import torch

from benchmarks.cpu_steal import StealMeter
from odoriko_core.body import Shape
from odoriko_core.diffusion.guidance import GENERATION_GUIDANCE_MIN_TIMESTEP
from odoriko_core.motion import MOTION_FPS
from odoriko_core.pipeline import Odoriko
from studio.panels.condition_panel import demo_tracks
from studio.server.app import Studio
from studio.session import Session
from tests.studio_clients import bare_tab, free_port
from tests.test_studio_e2e import CHROMIUM, CHROMIUM_ARGS, open_tab, pause_at, row, set_number, wait_until


def _row(name: str, values: list[float], target: float | None = None) -> None:
    """One table row, printed at once: a run that stops half-way still leaves what it measured."""
    median = statistics.median(values)
    versus = "" if target is None else f"{median / target:.2f}× the {target:g} s target"
    print(f"| {name} | {median:.2f} | {min(values):.2f} | {max(values):.2f} | {versus} |", flush=True)


# In the page: from Enter going down in the β box to the status line first reporting the new motion (it
# is sent after the meshes), both by performance.now(), so the figure is the browser's own. Mutations are
# watched on the whole document: viser re-renders the status paragraph rather than editing it.
EDIT_TIMER_JS = """box => {
    window.__odorikoEditMs = null;
    let pressed = null;
    box.addEventListener("keydown", e => { if (e.key === "Enter") pressed = performance.now(); }, {once: true});
    const observer = new MutationObserver(mutations => {
        if (pressed === null) return;
        if (mutations.some(m => (m.target.textContent || "").includes("after the edit"))) {
            window.__odorikoEditMs = performance.now() - pressed; observer.disconnect();
        }
    });
    observer.observe(document.body, {subtree: true, childList: true, characterData: true});
}"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--edits", type=int, default=8)
    parser.add_argument("--seconds", type=float, default=5.0, help="clip duration")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--screenshot", type=Path, default=None, help="save the page with a three-body sweep here")
    parser.add_argument("--tabs", type=int, default=3, help="tabs of six bodies for the traffic and memory run")
    parser.add_argument(
        "--edits-only", action="store_true", help="stop after the β edits: a before/after run of the slider path"
    )
    parser.add_argument(
        "--guidance-min-timestep",
        type=int,
        default=GENERATION_GUIDANCE_MIN_TIMESTEP,
        help="the first tab's Guide from t, and the generate call alone's (0: guided at every step, as before)",
    )
    parser.add_argument(
        "--shadows", action="store_true", help="every tab with shadows on, as before they were off by default"
    )
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    from playwright.sync_api import sync_playwright

    steal = StealMeter()
    frames = round(args.seconds * 20)
    print(
        f"threads={args.threads} OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY', 'unset')} frames={frames} "
        f"shadows={'on' if args.shadows else 'off'}",
        f"guided at t ≥ {args.guidance_min_timestep}",
        flush=True,
    )
    launched = time.perf_counter()
    model = Odoriko.from_pretrained()
    loaded_s = time.perf_counter() - launched
    started = time.perf_counter()
    running = Studio(model, untrained=False, host="127.0.0.1", port=free_port(), shadows=args.shadows)
    serving_s = time.perf_counter() - started
    print(
        f"launch: model loaded in {loaded_s:.2f} s, studio serving {serving_s:.2f} s later "
        f"(ready {loaded_s + serving_s:.2f} s, target 15 s)",
        flush=True,
    )
    tracks = list(demo_tracks().values())
    wait_until(lambda: running.tracks.get(tracks[0]) is not None, what="the first bundled track", timeout=120.0)
    print(
        f"the first bundled track ready {time.perf_counter() - started:.2f} s after the studio started (target 3 s)",
        flush=True,
    )
    wait_until(lambda: all(running.tracks.get(t) is not None for t in tracks), what="every bundled track", timeout=300)

    print("\n| measurement | median (s) | min (s) | max (s) | against the target |")
    print("|---|---:|---:|---:|---|", flush=True)
    generate_s = []
    for beta in (0.0, 1.0, -1.0):  # the launch's warm-up is done: the model alone
        began = time.perf_counter()
        model.generate(
            text="a person walks forward",
            shapes=[Shape("male").with_beta(0, beta)],
            num_frames=frames,
            guidance_min_timestep=args.guidance_min_timestep,
        )
        generate_s.append(time.perf_counter() - began)
    _row("generate call alone, one body", generate_s)
    try:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            page, session = open_tab(browser, running)
            row(page, "Prompt").locator("input").fill("a person walks forward")
            set_number(page, "Duration (s)", args.seconds)
            session.conditions.guidance_min_timestep.value = args.guidance_min_timestep
            page.get_by_role("button", name="Generate").click()
            wait_until(
                lambda: session.lineup.bodies[0].clip is not None and session.viewport.clock.playing, what="the motion"
            )
            page.get_by_role("tab", name="Bodies").click()
            in_browser = []
            for edit in range(args.edits):
                before = len(session.shape_edits.latencies)
                session.tab.set_status("Editing")
                page.get_by_text("Editing", exact=True).wait_for()
                box = row(page, "β0 size").locator("input[type=text]")
                box.fill(str(round(-2.0 + 4.0 * (edit % 5) / 4, 2) + 0.1 * (edit // 5)))
                box.evaluate(EDIT_TIMER_JS)
                box.press("Enter")
                page.wait_for_function("window.__odorikoEditMs !== null", timeout=120_000)
                in_browser.append(float(page.evaluate("window.__odorikoEditMs")) / 1000.0)
                wait_until(
                    lambda before=before: len(session.shape_edits.latencies) > before, what=f"edit {edit}'s motion"
                )
            _row("β slider released → new motion, in the session", session.shape_edits.latencies[: args.edits])
            _row("β slider released → new motion, in the page", in_browser, target=1.0)
            if not args.edits_only:
                _tabs_playback_memory(browser, running, page, session, args, frames)
            browser.close()
    finally:
        running.stop()
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    print(f"peak memory of the studio process (model, every tab, the benchmark's own calls): {peak:.2f} GiB")
    print(f"CPU time taken by the hypervisor (steal) during the run: {steal.share():.0%}")


def _tabs_playback_memory(  # noqa: ANN001 - Playwright objects
    browser, running: Studio, page, session: Session, args: argparse.Namespace, frames: int
) -> None:
    """The rows after the edits: a second tab and its reload, six bodies playing, memory; the screenshot."""
    for behind, where in ((False, "drawing beside it"), (True, "behind it")):
        tab_open, reload = _second_tab(browser, running, page, behind=behind)
        _row(f"a new tab usable while another generates, the other {where}", [tab_open], target=3.0)
        _row(f"that tab reloaded, the other {where}", [reload], target=3.0)
    traffic, fps, resident = _six_body_tabs(browser, running, tabs=args.tabs, seconds=args.seconds)
    print(f"\nsix bodies playing: {traffic:.0f} bytes per frame received by the page, {fps:.1f} frames/s drawn")
    print(f"studio process with {args.tabs} tabs of six bodies open: {resident:.2f} GiB resident (target 2 GiB)")
    if args.screenshot is not None:
        page.get_by_text("View", exact=True).click()  # "In place": the walkers stay side by side
        row(page, "In place").locator("input[type=checkbox]").check()
        page.get_by_role("tab", name="Bodies").click()  # the six-body part may have left another tab open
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


# What Chromium does to a tab that is not in front: its requestAnimationFrame callbacks wait, so it draws
# nothing until it is shown again (here: until __odorikoShow()).
HOLD_FRAMES_JS = """() => {
    const held = [], request = window.requestAnimationFrame.bind(window);
    window.requestAnimationFrame = callback => held.push(callback);
    window.__odorikoShow = () => { window.requestAnimationFrame = request; held.splice(0).forEach(request); };
}"""


def _second_tab(browser, running: Studio, first, *, behind: bool) -> tuple[float, float]:  # noqa: ANN001
    """Seconds until a second tab shows its body and answers, while the first tab's Generate runs; then
    until that tab, reloaded, does so again. `behind`: the first page draws nothing meanwhile, as a tab
    that the new one went in front of."""
    first.get_by_role("tab", name="Condition").click()
    if behind:
        first.evaluate(HOLD_FRAMES_JS)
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
    if behind:
        first.evaluate("window.__odorikoShow()")
    return tab_open, reload


def _resident_gib() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 2**20
    return float("nan")


FRAME_RATE_JS = """() => new Promise(done => {
    let frames = 0; const start = performance.now();
    const tick = () => { frames++; if (performance.now() - start < 3000) requestAnimationFrame(tick);
                         else done(frames * 1000 / (performance.now() - start)); };
    requestAnimationFrame(tick);
})"""


def _six_bodies(session: Session, *, seconds: float) -> None:
    """A six-body β0 sweep of a walk, as the Sweep panel makes it, and wait for its motion."""
    session.conditions.prompt.value = "a person walks forward"
    session.conditions.seconds.value = seconds
    session.sweep(session.bodies_panel.sweep_axis.options[0], -2.0, 2.0, 6)  # β0
    wait_until(
        lambda: len(session.lineup.bodies) == 6 and all(b.clip is not None for b in session.lineup.bodies),
        what="six bodies",
        timeout=180.0,
    )


def _six_body_tabs(browser, running: Studio, *, tabs: int, seconds: float) -> tuple[float, float, float]:  # noqa: ANN001
    """`tabs - 1` tabs of bare WebSocket clients (on two cores a second software-WebGL page starves the
    first) and one browser page, each with a six-body sweep; in the page, while it plays, the bytes
    received per played frame and the frame rate drawn; then the process's resident memory with every
    tab open."""
    with contextlib.ExitStack() as bare_tabs:
        for _ in range(tabs - 1):
            session = bare_tabs.enter_context(bare_tab(running))
            _six_bodies(session, seconds=seconds)
            session.viewport.play(False)  # one tab plays, as a user watches one
        received = [0]
        page = browser.new_context(viewport={"width": 1280, "height": 800}).new_page()
        page.on(
            "websocket",
            lambda ws: ws.on(
                "framereceived",
                lambda data: received.__setitem__(
                    0, received[0] + len(data if isinstance(data, bytes) else data.encode())
                ),
            ),
        )
        before = set(running.sessions)
        page.goto(running.url)
        page.get_by_role("button", name="Generate").wait_for(timeout=180_000)
        wait_until(lambda: set(running.sessions) - before, what="the tab's session")
        (key,) = set(running.sessions) - before
        session = running.sessions[key]
        _six_bodies(session, seconds=seconds)
        wait_until(lambda: session.viewport.clock.playing, what="playback")
        page.wait_for_timeout(1000)
        start_bytes, started = received[0], time.perf_counter()
        fps = float(page.evaluate(FRAME_RATE_JS))
        # Frames played, from the time: the clip loops, and a window longer than the clip would wrap a
        # difference of frame numbers (which is how earlier runs read 967, 5,542 and 22,172 bytes).
        played = (time.perf_counter() - started) * MOTION_FPS * session.viewport.clock.speed
        traffic = (received[0] - start_bytes) / max(played, 1.0)
        resident = _resident_gib()
        page.context.close()
    return traffic, fps, resident


if __name__ == "__main__":
    main()
