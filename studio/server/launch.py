"""The studio's launch: its flags, and the checks that end a bad launch in one line before the model and
the web server (seconds of imports) are loaded."""

from __future__ import annotations

import argparse
import errno
import socket
import sys
from collections.abc import Sequence
from pathlib import Path

from odoriko_core.io import interrupt_on_sigterm
from studio.server.guard import check_token


class StudioStartError(RuntimeError):
    """The studio could not start as asked (its port is taken, for instance); the message says what to do."""


def _port(text: str) -> int:
    if not text.isdigit() or not 0 <= int(text) <= 65535:
        raise argparse.ArgumentTypeError(f"a port is an integer in [0, 65535] (0: any free one), got {text!r}")
    return int(text)


def _token(text: str) -> str:
    if text == "":  # `--token` alone: a random one
        return text
    try:
        return check_token(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from error


def check_listen(host: str, port: int) -> None:
    """Bind `host:port` for a moment, so that an unknown host, an address not on this machine or a port in
    use ends the launch in one line before the model loads (viser's own bind runs in its thread, where a
    failure would leave the launch waiting)."""
    try:
        family, kind, protocol, _, address = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)[0]
    except (socket.gaierror, UnicodeError) as error:
        raise StudioStartError(f"--host {host!r} is not an address or a name this machine can resolve") from error
    with socket.socket(family, kind, protocol) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind(address)
        except OSError as error:
            if error.errno == errno.EADDRINUSE:
                raise StudioStartError(
                    f"port {port} is already in use: stop what holds it, or pass another --port"
                ) from error
            raise StudioStartError(f"cannot listen on {host} port {port}: {error.strerror}") from error


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="launch_studio.py",
        description="Odoriko Studio: shape-aware motion in the browser. Each browser tab is its own session; "
        "all tabs share one model through one job queue.",
    )
    parser.add_argument(
        "--checkpoint",
        type=Path,
        default=None,
        metavar="DIR",
        help="checkpoint directory (config.json, model.safetensors, statistics); default: the "
        "demo checkpoint in assets/checkpoints/demo, or an untrained model if it is missing",
    )
    parser.add_argument(
        "--smpl-dir",
        type=Path,
        default=None,
        metavar="DIR",
        help="folder with real SMPL model files (SMPL_FEMALE/MALE/NEUTRAL .pkl or .npz); "
        "default: $ODORIKO_SMPL_DIR, else the bundled body in assets/body",
    )
    parser.add_argument(
        "--host",
        default="127.0.0.1",
        help="interface to listen on (default: 127.0.0.1, this machine only; 0.0.0.0 exposes the "
        "studio to the network)",
    )
    parser.add_argument("--port", type=_port, default=8080, help="port to listen on (default: 8080; 0: any free one)")
    parser.add_argument(
        "--token",
        type=_token,
        nargs="?",
        const="",
        default=None,
        metavar="TOKEN",
        help="require this access token (8-256 of A-Z a-z 0-9 . _ ~ -; a random one if none is given): the "
        "studio is then opened only through the printed link, a reusable secret. Use it with --host beyond "
        "loopback",
    )
    parser.add_argument(
        "--shadows",
        action="store_true",
        help="open every tab with shadows on (View panel); off by default, since a browser without a "
        "GPU draws them in software, slowing every tab",
    )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        check_listen(args.host, args.port)
    except StudioStartError as error:
        print(f"launch_studio.py: error: {error}", file=sys.stderr)
        return 2
    interrupt_on_sigterm()  # stops the studio as Ctrl-C does: its tabs closed, its temporary folder removed
    from studio.server.app import run

    return run(args)
