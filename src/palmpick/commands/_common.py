"""Helpers the subcommands share: one-object-per-line JSON output, the options several commands take
(--config, --robot, --hand; the Zenoh ones are in _remote_args.py), and the argument types that check a
value where it is parsed (so a wrong one stops the command before any work starts).

Each type below is an argparse `type=`: a bad value is argparse's one-line error and exit status 2. An
output path is checked the same way: its folder must exist and be writable, a directory is not a file, and
an image's suffix must be one matplotlib writes. Inputs (a recording, a session) are checked by
`input_file` when the command runs: a missing or unreadable input is exit status 1 (palmpick.errors).

pathlib is imported in the functions that check a path: a command that takes none (`palmpick ik`) starts
without it.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from typing import TYPE_CHECKING, Any

from palmpick.errors import InputError

if TYPE_CHECKING:
    from pathlib import Path

# what matplotlib's Agg backend writes (Figure.savefig), named without importing matplotlib
IMAGE_SUFFIXES = (".png", ".pdf", ".svg", ".svgz", ".jpg", ".jpeg", ".tif", ".tiff", ".webp", ".eps", ".ps")


def _clean(value: object) -> object:
    # JSON has no NaN/Infinity: those become null rather than invalid JSON.
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if hasattr(value, "tolist"):
        return _clean(value.tolist())
    return value


def emit(obj: dict[str, Any]) -> None:
    """Print one JSON object on one line and flush (consumers read line by line)."""
    sys.stdout.write(json.dumps(_clean(obj), separators=(", ", ": ")) + "\n")
    sys.stdout.flush()


def add_config_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--config",
        metavar="ROBOT.toml",
        help="robot config (default: the paper's arm, palmpick/configs/paper.toml)",
    )


def add_robot_option(
    parser: argparse.ArgumentParser,
    kinds: Sequence[str] = ("sim", "serial", "dynamixel"),
    default: str = "sim",
) -> None:
    """--robot, its help listing exactly the kinds this command accepts (robots/spec.py's ROBOT_KINDS).
    The spec is parsed when the command runs (robots/spec.parse_robot_spec): an unknown robot is an
    input error (exit status 1) naming the kinds, as a robot the panel is asked to connect is."""
    from palmpick.robots.spec import ROBOT_KINDS

    forms = [
        f"{ROBOT_KINDS[k][0]} ({ROBOT_KINDS[k][1]}{', the default' if k == default else ''})" for k in kinds
    ]
    parser.add_argument("--robot", default=default, metavar="ROBOT", help="the robot: " + ", ".join(forms))


def add_session_options(
    parser: argparse.ArgumentParser,
    robots: Sequence[str],
    hands: Sequence[str],
    hand: str,
    fruits: int,
    seed: int,
    seeds: str = "the tree",
) -> None:
    """What a live session is made of, as demo and serve take it: --robot, --hand, --fruits, --seed."""
    add_robot_option(parser, robots)
    add_hand_option(parser, hands, hand)
    add_tree_options(parser, fruits, seed, seeds)


def add_tree_options(
    parser: argparse.ArgumentParser, fruits: int, seed: int, seeds: str = "the tree"
) -> None:
    """--fruits and --seed of the simulated tree (robots/sim/scene.py); `seeds` says what else the seed draws."""
    parser.add_argument(
        "--fruits", type=FRUITS, default=fruits, help=f"fruit on the simulated tree (default {fruits})"
    )
    parser.add_argument("--seed", type=SEED, default=seed, help=f"seed of {seeds} (default {seed})")


def add_hand_option(parser: argparse.ArgumentParser, kinds: Sequence[str], default: str | None) -> None:
    """--hand, the hand source, its help listing the kinds this command accepts (hand/spec.py)."""
    from palmpick.hand.spec import HAND_KINDS

    forms = [
        f"{HAND_KINDS[k][0]} ({HAND_KINDS[k][1]}{', the default' if k == default else ''})" for k in kinds
    ]
    parser.add_argument(
        "--hand", default=default, metavar="HAND", help="the hand source: " + ", ".join(forms)
    )


# ---- numbers -------------------------------------------------------------------------------------------


def _finite(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return v


def float_in(
    lo: float | None = None, hi: float | None = None, *, lo_open: bool = False
) -> Callable[[str], float]:
    """A finite number in [lo, hi] ((lo, hi] with lo_open); either bound may be None."""

    def parse(text: str) -> float:
        v = _finite(text)
        if (lo is not None and (v < lo or (lo_open and v == lo))) or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(f"must be {_bounds(lo, hi, lo_open)}, got {text}")
        return v

    parse.__name__ = "number"  # argparse names the type in "invalid number value"
    parse.bounds = (lo, hi)  # type: ignore[attr-defined]  # for the bad-input tests: what lies outside
    return parse


def int_in(lo: int | None = None, hi: int | None = None) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(f"must be a whole number {_bounds(lo, hi, False)}, got {text}")
        return v

    parse.__name__ = "integer"
    parse.bounds = (lo, hi)  # type: ignore[attr-defined]
    return parse


def _bounds(lo: float | None, hi: float | None, lo_open: bool) -> str:
    if lo is not None and hi is not None:
        return f"in {'(' if lo_open else '['}{lo}, {hi}]"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {lo}"
    return f"<= {hi}"


finite_float = float_in()  # a coordinate, an angle with no range of its own
positive_float = float_in(0.0, lo_open=True)  # a pace, a duration
nonnegative_float = float_in(0.0)
count = int_in(0)
tcp_port = int_in(0, 65535)  # 0: the OS picks a free one
share = float_in(0.0, 1.0)  # a rate in [0, 1]
FRUITS = int_in(0, 40)  # the simulated tree (robots/sim/scene.py places at most 40)
SEED = int_in(0, 2**32 - 1)  # numpy's SeedSequence takes any non-negative integer; 32 bits is plenty


def protocol1_baud(text: str) -> int:
    """A baud rate of the MX-28 / AX-12A e-manuals' Protocol 1.0 table (palmpick.config.PROTOCOL1_BAUDS)."""
    from palmpick.config import PROTOCOL1_BAUDS

    v = int_in(1)(text)
    if v not in PROTOCOL1_BAUDS:  # a baud rate is one of a list, not a range
        raise argparse.ArgumentTypeError(
            f"{v} is not a Protocol 1.0 baud rate (the e-manual lists {', '.join(map(str, PROTOCOL1_BAUDS))})"
        )
    return v


protocol1_baud.bounds = (9_600, 1_000_000)  # type: ignore[attr-defined]


# ---- paths ---------------------------------------------------------------------------------------------


def return_delay_us(text: str) -> int:
    """A servo's Return Delay Time in us (control table address 5: 2 us per unit, 0..254 units)."""
    v = int_in(0, 508)(text)
    if v % 2:
        raise argparse.ArgumentTypeError(f"must be even (2 us steps), got {v}")
    return v


def _writable_file(text: str, suffixes: tuple[str, ...] | None) -> str:
    from pathlib import Path

    p = Path(text)
    if not text or text.endswith(os.sep):
        raise argparse.ArgumentTypeError(f"{text!r} is a folder name, not a file")
    if p.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a directory, not a file")
    if suffixes and p.suffix.lower() not in suffixes:
        raise argparse.ArgumentTypeError(
            f"{text}: unsupported file type {p.suffix or '(none)'!r} (use {', '.join(suffixes)})"
        )
    parent = p.parent
    if not parent.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: no such folder {parent}")
    if not _can_write(p if p.exists() else None, parent):
        raise argparse.ArgumentTypeError(f"{text}: not writable")
    return text


def _can_write(existing: Path | None, folder: Path) -> bool:
    """Tried, not guessed from the mode bits (root passes os.access everywhere): an existing file opened
    for appending (nothing written), or a probe file made in the folder and removed at once."""
    try:
        if existing is not None:
            os.close(os.open(existing, os.O_WRONLY | os.O_APPEND))
        else:
            import tempfile  # here: only a command that writes a file pays for its import (startup)

            fd, probe = tempfile.mkstemp(prefix=".palmpick-probe-", dir=folder)
            os.close(fd)
            os.unlink(probe)
    except OSError:
        return False
    return True


def output_file(*suffixes: str) -> Callable[[str], str]:
    """A file the command will write: its folder exists and is writable, it is not a directory, and its
    suffix is one of `suffixes` (any when none given)."""

    def parse(text: str) -> str:
        return _writable_file(text, tuple(s.lower() for s in suffixes) or None)

    parse.__name__ = "output file"
    parse.output = "file"  # type: ignore[attr-defined]  # for the bad-input tests
    parse.suffixes = tuple(suffixes)  # type: ignore[attr-defined]
    return parse


image_file = output_file(*IMAGE_SUFFIXES)


def output_dir(text: str) -> str:
    """A folder the command writes into: an existing writable folder, or a new one in an existing folder."""
    from pathlib import Path

    p = Path(text)
    if p.exists() and not p.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a file, not a folder")
    if p.is_dir():
        if not _can_write(None, p):
            raise argparse.ArgumentTypeError(f"{text}: not writable")
        return text
    if not p.parent.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: no such folder {p.parent}")
    if not _can_write(None, p.parent):
        raise argparse.ArgumentTypeError(f"{text}: cannot create it in {p.parent} (not writable)")
    return text


output_dir.output = "dir"  # type: ignore[attr-defined]


@contextlib.contextmanager
def removed_on_error(path: str | os.PathLike | None) -> Iterator[None]:
    """A file the block starts writing (a session recording) is removed again if the block fails: a
    command that stops on bad input leaves nothing behind. A file that was there before is left alone."""
    from pathlib import Path

    existed = path is None or Path(path).exists()
    try:
        yield
    except BaseException:
        if not existed:
            Path(path).unlink(missing_ok=True)  # type: ignore[arg-type]
        raise


def input_path(text: str) -> str:
    """The argparse type of a file the command reads: only named here (an empty name is refused); the
    command checks it with input_file when it runs, so a missing or bad input is exit status 1."""
    if not text:
        raise argparse.ArgumentTypeError("an empty file name")
    return text


input_path.input = True  # type: ignore[attr-defined]  # for the bad-input tests


def input_file(path: str | os.PathLike, what: str = "file") -> Path:
    """A file the command reads: there, a regular file, readable; else InputError (exit status 1)."""
    from pathlib import Path

    p = Path(path)
    if not p.exists():
        raise InputError(f"no such {what}: {p}")
    if p.is_dir():
        raise InputError(f"{p} is a directory, not a {what}")
    if not os.access(p, os.R_OK):
        raise InputError(f"{p}: not readable")
    return p
