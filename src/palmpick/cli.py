"""The `palmpick` command line: one table of subcommands, one error path.

COMMANDS maps each name to the module that holds it and the line `palmpick --help` shows. A module has
`add_arguments(parser)` (argparse only: it imports nothing heavy) and `run(args) -> int`; only the module
of the command being run is imported, so `palmpick ik` never loads websockets, MuJoCo or the interface. A
module may also define PARSER (extra keyword arguments of its parser, e.g. a description), and LOGS = False
when nothing it runs logs (`ik`: one answer, printed): then the logging module, a noticeable part of a short
command's start-up, is set up only when -v asks for it. Adding a command is one entry here and its module.

Every user mistake ends here as one line on stderr, never a traceback: exit 2 for a command line that is
wrong by itself (argparse's errors, palmpick.errors.UsageError: a number out of range, an output path that
cannot be written), exit 1 for an input that was read and is bad (every other PalmpickError: a config, a
recording, a device). The CLI is the only place that prints; library code logs.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence
from typing import NoReturn

from palmpick import __version__
from palmpick.errors import EXIT_USAGE, PalmpickError

# name -> (module, help), in the order `palmpick --help` lists them
COMMANDS: dict[str, tuple[str, str]] = {
    "demo": (
        "palmpick.commands.demo",
        "the mission: the synthetic operator picks a simulated tree (Table 4)",
    ),
    "ik": ("palmpick.commands.ik", "inverse kinematics with the four-step choice (frame {4} origin, metres)"),
    "table2": ("palmpick.commands.table2", "Table 2 (IK of points A-E) recomputed beside the printed values"),
    "workspace": (
        "palmpick.commands.workspace",
        "Fig. 10: top view and the x0 = 0 cross-section with the ring",
    ),
    "map": (
        "palmpick.commands.map",
        "Leap palm position (mm) -> waist angle, radius, height, target (eq. 28)",
    ),
    "plot-filter": ("palmpick.commands.plot_filter", "Fig. 8 for a recording: raw vs filtered palm position"),
    "bench": ("palmpick.commands.bench", "benchmarks beside their peers: ik, signal, latency, remote, loop"),
    "serve": ("palmpick.commands.serve", "the operator interface (browser) on a live robot and hand"),
    "report": (
        "palmpick.commands.report",
        "Table 4 (response, double tap, targeting) for a recorded session",
    ),
    "replay": ("palmpick.commands.replay", "run a Leap recording through the pipeline (taps, picks, frames)"),
    "record": ("palmpick.commands.record", "record a live hand source as JSONL of WebSocket messages"),
    "fake-leap": (
        "palmpick.commands.fake_leap",
        "play a recording as a Leap service on loopback (WebSocket)",
    ),
    "robot-station": ("palmpick.commands.robot_station", "remote operation: the robot's station (Zenoh)"),
    "operator": ("palmpick.commands.operator", "remote operation: the operator's station (Zenoh)"),
    "emulate": ("palmpick.commands.emulate", "run the firmware emulator on a pty and print its port"),
    "bringup": ("palmpick.commands.bringup", "set up a new arm's servos on the Dynamixel bus"),
}

DEFAULT_CONFIG_FILE = os.path.join(os.path.dirname(__file__), "configs", "paper.toml")
DESCRIPTION = """\
palmpick: a Leap Motion palm steers a Dynamixel fruit-picking arm; a double finger tap picks (after
Chen et al. 2024). `palmpick COMMAND --help` tells more about each command."""
EPILOG = f"""\
the robot config: every command that drives or computes the arm takes --config ROBOT.toml; without it
they use the paper's arm, from
  {DEFAULT_CONFIG_FILE}
(copy it to describe your own arm)."""


class _Parser(argparse.ArgumentParser):
    """argparse, its errors one line (usage is one `--help` away) and exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: error: {one_line(message)} (see {self.prog} --help)\n")

    def _get_formatter(self) -> argparse.HelpFormatter:
        # argparse makes a formatter for every argument it adds (to check its metavar), and a formatter
        # left to find the width itself imports shutil (and bz2, lzma with it) for get_terminal_size: a
        # noticeable part of a short command's start-up. The same width, as shutil finds it (COLUMNS, else
        # the terminal on stdout, else 80), less the 2 columns HelpFormatter keeps free.
        return self.formatter_class(prog=self.prog, width=_terminal_columns() - 2)  # type: ignore[call-arg]


def _terminal_columns() -> int:
    """shutil.get_terminal_size()'s columns: COLUMNS if a positive number, else stdout's terminal, else 80."""
    try:
        columns = int(os.environ.get("COLUMNS", ""))
    except ValueError:
        columns = 0
    if columns > 0:
        return columns
    try:
        return (os.get_terminal_size(sys.__stdout__.fileno()).columns if sys.__stdout__ else 0) or 80
    except (ValueError, OSError):  # not a terminal, or stdout closed
        return 80


def one_line(text: str, limit: int = 400) -> str:
    """A message as one printable line: binary input read from a file is never echoed raw (control and
    non-printable characters escaped, as repr() does), and a long one is cut."""
    flat = " ".join(str(text).split())
    # U+FFFD is what undecodable bytes became: escaped too, so binary never reads as text
    safe = "".join(c if c.isprintable() and c != "\ufffd" else ascii(c)[1:-1] for c in flat)
    return safe if len(safe) <= limit else safe[: limit - 3] + "..."


def _command_in(argv: Sequence[str]) -> str | None:
    # the top level takes only flags (-v, --version, -h): the first other word names the command
    return next((a for a in argv if not a.startswith("-")), None)


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of `command`: its module imported and its arguments added. The other commands are
    neither imported nor given a parser (parsing a command needs only its own arguments, and each parser
    argparse builds costs start-up: gettext searches for its translations three times a parser). Without
    a command, or with a word that is none, every command is listed, for --help and argparse's error."""
    parser = _Parser(
        prog="palmpick",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"palmpick {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="log more (-vv: debug)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module_name, help_text) in COMMANDS.items():
        if name != command:
            if command not in COMMANDS:
                sub.add_parser(name, help=help_text)
            continue
        module = importlib.import_module(module_name)
        p = sub.add_parser(
            name, help=help_text, **{"description": help_text, **getattr(module, "PARSER", {})}
        )
        module.add_arguments(p)
        p.set_defaults(func=module.run, logs=getattr(module, "LOGS", True))
    return parser


def _set_up_logging(verbose: int) -> None:
    import logging

    level = [logging.WARNING, logging.INFO, logging.DEBUG][min(verbose, 2)]
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        parser = build_parser(_command_in(argv))
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version (0) and argparse's one-line errors (2)
        return exc.code if isinstance(exc.code, int) else 0 if exc.code is None else EXIT_USAGE
    if args.verbose or getattr(args, "logs", True):
        _set_up_logging(args.verbose)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_USAGE
    try:
        return int(args.func(args) or 0)
    except PalmpickError as exc:
        print(f"palmpick {args.command}: {one_line(str(exc))}", file=sys.stderr)
        return exc.exit_status
    except BrokenPipeError:
        return 0
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
