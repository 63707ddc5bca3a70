"""Where a new tab's seconds go: the server's part (a tab's `Session` built for a bare WebSocket client)
against Chromium's (tabs opened one after another in one headless browser, each left drawing, until its
Generate button shows), a reload of the last one, and then, three seconds on (its scene settled, as a
page a user has looked at), the time that tab takes to leave for a blank page: the old page's teardown,
which a reload or a closing tab waits for. Software WebGL on these machines.

    OMP_WAIT_POLICY=PASSIVE python -m benchmarks.probes.tab_open_cost --tabs 3
"""

from __future__ import annotations

import argparse
import statistics
import time

from playwright.sync_api import sync_playwright

from odoriko_core.pipeline import Odoriko
from studio.server.app import Studio
from tests.studio_clients import bare_tab, free_port
from tests.test_studio_e2e import CHROMIUM, CHROMIUM_ARGS


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tabs", type=int, default=3)
    args = parser.parse_args()
    running = Studio(Odoriko.from_pretrained(), untrained=False, port=free_port())
    try:
        server_s = []
        for _ in range(3):
            start = time.perf_counter()
            with bare_tab(running):
                server_s.append(time.perf_counter() - start)
        print(f"server: a bare tab's session ready in {', '.join(f'{s:.2f}' for s in server_s)} s", flush=True)
        print(f"(median after the first: {statistics.median(server_s[1:]):.2f} s)", flush=True)
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            page = None
            for index in range(args.tabs):
                page = browser.new_context(viewport={"width": 1280, "height": 800}).new_page()
                start = time.perf_counter()
                page.goto(running.url)
                page.get_by_role("button", name="Generate").wait_for(timeout=300_000)
                print(f"browser tab {index + 1} (with {index} open): usable after {time.perf_counter() - start:.2f} s")
            start = time.perf_counter()
            page.reload()
            page.get_by_role("button", name="Generate").wait_for(timeout=300_000)
            print(f"the last tab reloaded: {time.perf_counter() - start:.2f} s", flush=True)
            page.wait_for_timeout(3000)
            start = time.perf_counter()
            page.goto("about:blank")
            print(f"the last tab left for a blank page: {time.perf_counter() - start:.2f} s", flush=True)
            browser.close()
    finally:
        running.stop()


if __name__ == "__main__":
    main()
