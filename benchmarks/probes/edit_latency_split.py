"""Where the seconds of a released β edit go, server side: the studio's own steps timed in a real
session (a bare WebSocket client stands in for the browser), the shipped checkpoint, one walking body
whose old motion keeps playing while the new one is sampled, as in the studio.

Each edit is one value (a click or a typed number: no drag), so the time includes the debounce. Beside
it, the same generate call timed alone, with nothing playing. `--browser` opens the tab in headless
Chromium instead, which draws the playing body on the same cores.

    OMP_WAIT_POLICY=PASSIVE python -m benchmarks.probes.edit_latency_split --edits 4 [--browser]
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import statistics
import time
from collections.abc import Callable

import torch

import studio.session
from odoriko_core.body import Shape
from odoriko_core.pipeline import Odoriko
from studio.server.app import Studio
from studio.shape_edits import DEBOUNCE_S
from tests.studio_clients import bare_tab, free_port, text_spec
from tests.test_studio_e2e import CHROMIUM, CHROMIUM_ARGS, open_tab

spent: dict[str, list[float]] = collections.defaultdict(list)


def _timed(owner: object, name: str, label: str) -> None:
    """Replace `owner.name` by the same callable, timed into `spent[label]`."""
    original: Callable[..., object] = getattr(owner, name)

    def timed(*args: object, **kwargs: object) -> object:
        start = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            spent[label].append(time.perf_counter() - start)

    setattr(owner, name, timed)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--edits", type=int, default=4)
    parser.add_argument("--seconds", type=float, default=5.0, help="clip duration")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--browser", action="store_true", help="the tab in headless Chromium, not a bare client")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    model = Odoriko.from_pretrained()
    running = Studio(model, untrained=False, port=free_port())
    spec = text_spec("a person walks forward", num_frames=round(args.seconds * 20), steps=25)
    try:
        with contextlib.ExitStack() as opened:
            if args.browser:
                from playwright.sync_api import sync_playwright

                playwright = opened.enter_context(sync_playwright())
                browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
                opened.callback(browser.close)
                _, tab = open_tab(browser, running)
            else:
                tab = opened.enter_context(bare_tab(running))
            tab._requested = spec
            tab._submit_motion(spec, list(tab.lineup.bodies), whole=True)
            while tab.lineup.bodies[0].clip is None:
                time.sleep(0.05)
            _timed(studio.session, "sample", "the generate call (old motion playing)")
            for owner, names in (
                (tab.viewport, ("build", "set_motion", "sync_timeline")),
                (tab, ("_retarget", "_deliver", "_refresh_measures")),
            ):
                for name in names:
                    _timed(owner, name, f"{type(owner).__name__}.{name}")
            for edit in range(args.edits):
                delivered = len(tab.shape_edits.latencies)
                tab.shape_edits.edit(Shape("female").with_beta(0, (-1.0) ** edit * (1 + edit) / args.edits))
                while len(tab.shape_edits.latencies) == delivered:
                    time.sleep(0.01)
            latencies = tab.shape_edits.latencies[-args.edits :]
            alone = []
            for _ in range(3):
                start = time.perf_counter()
                model.generate(text=spec.text, shapes=[Shape("female")], num_frames=spec.num_frames)
                alone.append(time.perf_counter() - start)
    finally:
        running.stop()
    print(
        f"{args.edits} edits of a {args.seconds:g} s clip: edit → new motion on screen, median "
        f"{statistics.median(latencies):.2f} s (debounce {DEBOUNCE_S} s included)"
    )
    print("| step | calls | mean (s) |\n|---|---:|---:|")
    for label, values in sorted(spent.items(), key=lambda item: -sum(item[1])):
        print(f"| {label} | {len(values)} | {statistics.mean(values):.3f} |")
    print(f"| the same generate call alone, nothing playing | 3 | {statistics.mean(alone):.3f} |")


if __name__ == "__main__":
    main()
