"""`palmpick report SESSION.mcap [--plots DIR] [--json]`: the paper's Table 4 for a recorded session."""

from __future__ import annotations

import argparse

from palmpick.commands._common import emit, input_file, input_path, output_dir
from palmpick.errors import InputError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("session", metavar="SESSION.mcap", type=input_path)
    p.add_argument(
        "--plots",
        metavar="DIR",
        type=output_dir,
        help="also draw palm.png, joints.png, targeting.png into DIR",
    )
    p.add_argument("--json", action="store_true", help="one JSON object instead of the table")


def run(args: argparse.Namespace) -> int:
    from palmpick.record.mcap_reader import read_session
    from palmpick.record.table4 import format_table, table4

    session = read_session(input_file(args.session, "session file"))
    if not session.events:
        # a file cut before its first event, or not a session at all: an empty Table 4 would read as one
        raise InputError(f"{args.session}: no session events (not a palmpick session, or cut short)")
    table = table4(session)
    out = table.as_dict() | {"config_hash": session.config_hash, "events": len(session.events)}
    if args.plots:
        from palmpick.record.plots import plot_session

        out["plots"] = [str(p) for p in plot_session(session, table, args.plots)]
    if args.json:
        emit(out)
    else:
        print(format_table(table))
        if session.config_hash:
            print(f"robot config hash {session.config_hash[:8]} ({session.metadata.get('robot_name', '?')})")
        for path in out.get("plots", []):
            print(f"plot: {path}")
    return 0
