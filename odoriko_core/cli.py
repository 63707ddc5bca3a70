"""The `odoriko` command. Each subcommand parses its flags here and calls into the library."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path


def _build_body(args: argparse.Namespace) -> int:
    from odoriko_core.body.build import build_body_files

    for path in build_body_files(Path(args.out)):
        print(path)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="odoriko", description="Shape-aware multimodal motion diffusion.")
    commands = parser.add_subparsers(dest="command", required=True)

    body = commands.add_parser("build-body", help="rebuild the bundled procedural body files (deterministic)")
    body.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "assets" / "body"),
                      help="output folder (default: assets/body)")
    body.set_defaults(handler=_build_body)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.handler(args))
    except (ValueError, FileNotFoundError, FileExistsError) as error:
        print(f"odoriko {args.command}: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
