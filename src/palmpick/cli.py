"""The `palmpick` command. Each subcommand lives in palmpick/commands/<name>.py with register() and run().

The CLI is the only place that prints; library code logs.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from palmpick import __version__
from palmpick.errors import PalmpickError

# Subcommand modules, in the order `palmpick --help` lists them. Each has register(subparsers).
COMMANDS = [
    "demo",
    "ik",
    "table2",
    "workspace",
    "map",
    "plot-filter",
    "bench",
    "serve",
    "report",
    "replay",
    "record",
    "fake-leap",
    "robot-station",
    "operator",
    "emulate",
    "bringup",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="palmpick", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"palmpick {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="log more (-vv: debug)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"palmpick.commands.{name.replace('-', '_')}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    level = [logging.WARNING, logging.INFO, logging.DEBUG][min(args.verbose, 2)]
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except PalmpickError as exc:
        print(f"palmpick {args.command}: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())
