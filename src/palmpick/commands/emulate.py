"""palmpick emulate: the lower computer's firmware on a new pty (or only its emulated Dynamixel bus).

Prints {"port": PATH} as its first line, then serves until stopped (Ctrl-C / SIGTERM). The servos, their
ids, models, baud and return delay come from the robot config. Control lines on stdin inject faults:
overload ID | overheat ID | clear ID | unplug MS | faults BYTE_RATE DROP_RATE | stats | quit.
"""

from __future__ import annotations

import argparse
import os

from palmpick.commands._common import (
    SEED,
    add_config_option,
    output_file,
    protocol1_baud,
    return_delay_us,
    share,
)

PARSER = {"description": __doc__, "formatter_class": argparse.RawDescriptionHelpFormatter}


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_config_option(p)
    p.add_argument(
        "--servos-only", action="store_true", help="expose only the emulated Protocol 1.0 servo bus"
    )
    p.add_argument(
        "--factory", action="store_true", help="servos at their factory baud and 500 us return delay"
    )
    p.add_argument("--baud", type=protocol1_baud, help="bus baud (default: the config's [bus] baud)")
    p.add_argument(
        "--return-delay-us", type=return_delay_us, help="Return Delay Time (default: the config's)"
    )
    p.add_argument(
        "--link",
        metavar="PATH",
        type=output_file(),
        help="also make PATH a symlink to the pty (kept across unplugs)",
    )
    p.add_argument(
        "--exec-log", metavar="FILE", type=output_file(), help="write every command the firmware executes"
    )
    p.add_argument("--byte-error-rate", type=share, default=0.0, help="flip a bit in this share of bytes")
    p.add_argument("--drop-line-rate", type=share, default=0.0, help="drop this share of host lines")
    p.add_argument("--seed", type=SEED, default=1)


def run(args: argparse.Namespace) -> int:
    from palmpick.config import load_config
    from palmpick.robots.lower.emulator import emulator_args, find_emulator

    cfg = load_config(args.config)
    argv = emulator_args(
        cfg,
        servos_only=args.servos_only,
        baud=args.baud,
        return_delay_us=args.return_delay_us,
        factory=args.factory,
        link=args.link,
        exec_log=args.exec_log,
        byte_error_rate=args.byte_error_rate,
        drop_line_rate=args.drop_line_rate,
        seed=args.seed,
    )
    binary = str(find_emulator())
    # exec: the emulator itself prints {"port": PATH} first and gets the signals directly
    os.execv(binary, [binary, *argv])
    return 0  # not reached
