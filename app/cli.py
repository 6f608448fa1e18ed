"""The ``cadpath`` console script: the library's commands plus ``cadpath studio``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from cadpath.cli import build_parser, run
from cadpath.demo import demo_project

__all__ = ["demo_project", "main", "parser"]


def _cmd_studio(args: argparse.Namespace) -> int:
    from .studio import run_studio

    run_studio(args.project, host=args.host, port=args.port, allow_origins=tuple(args.allow_origin))
    return 0


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"port must be a whole number from 1 to 65535, got {text!r}") from None
    if not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"port must be from 1 to 65535, got {value}")
    return value


def parser() -> argparse.ArgumentParser:
    p, sub = build_parser(return_subparsers=True)
    studio = sub.add_parser(
        "studio", help="open the browser studio on a project (a copy of the bundled demo by default)"
    )
    studio.add_argument(
        "project",
        nargs="?",
        help="project JSON file (default: a copy of the bundled demo, saved by Save as into the working folder, or ~/cadpath-projects when that is a cadpath checkout)",
    )
    studio.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1, this machine only)")
    studio.add_argument("--port", type=_port, default=8080, help="port (1-65535, default 8080)")
    studio.add_argument(
        "--allow-origin",
        action="append",
        default=[],
        help="another web origin allowed to connect, e.g. http://my-host:8080 (repeatable)",
    )
    studio.set_defaults(func=_cmd_studio)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    return run(parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
