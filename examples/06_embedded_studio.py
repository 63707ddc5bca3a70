"""The studio embedded in a script: your own model object, your own port, stopped when you are done.

`Studio` is what `launch_studio.py` starts; here the script holds it, so it can load any checkpoint,
watch the sessions (one per browser tab) and stop it. Open the printed address in a browser.

    python examples/06_embedded_studio.py --seconds 600
"""

from __future__ import annotations

import argparse
import time

from odoriko_core.pipeline import Odoriko
from studio.server.app import Studio


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--port", type=int, default=8090)
    parser.add_argument("--seconds", type=float, default=60.0, help="how long to serve before stopping")
    args = parser.parse_args()

    studio = Studio(Odoriko.from_pretrained(), untrained=False, port=args.port)
    print(f"Odoriko Studio at {studio.url} for {args.seconds:.0f} s", flush=True)
    try:
        deadline = time.monotonic() + args.seconds
        while time.monotonic() < deadline:
            time.sleep(min(1.0, max(deadline - time.monotonic(), 0.0)))
        print(f"{len(studio.sessions)} tab(s) open at the end")
    finally:
        studio.stop()


if __name__ == "__main__":
    main()
