"""The ``cadpath`` command line.

Exit codes: 0 success, 1 the result has failures, 2 bad input (the error on stderr).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from cadpath.errors import CadpathError


def _cmd_demo(args: argparse.Namespace) -> int:
    from cadpath.demo import demo_path
    from cadpath.summary import format_summary

    path = demo_path(step=args.step_mm / 1e3, spacing=args.spacing)
    targets = path.discretize()
    print(format_summary(path, targets))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = argparse.ArgumentParser(prog="cadpath", description="Robot paths from CAD: discretize, check, export.")
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="discretize the bundled demo path and print its summary")
    demo.add_argument("--step-mm", type=float, default=5.0, help="distance between targets [mm] (default 5)")
    demo.add_argument("--spacing", choices=["paper", "uniform"], default="paper")
    demo.set_defaults(func=_cmd_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    args = build_parser().parse_args(argv)
    try:
        code: int = args.func(args)
    except CadpathError as err:
        print(f"cadpath: error: {err}", file=sys.stderr)
        return 2
    return code


if __name__ == "__main__":
    sys.exit(main())
