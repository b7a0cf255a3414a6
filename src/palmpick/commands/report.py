"""`palmpick report SESSION.mcap [--plots DIR] [--json]`: the paper's Table 4 for a recorded session."""

from __future__ import annotations

import argparse

from palmpick.commands._common import emit


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("report", help="Table 4 (response, double tap, targeting) for a recorded MCAP session")
    p.add_argument("session", metavar="SESSION.mcap")
    p.add_argument("--plots", metavar="DIR", help="also draw palm.png, joints.png, targeting.png into DIR")
    p.add_argument("--json", action="store_true", help="one JSON object instead of the table")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from palmpick.record.mcap_reader import read_session
    from palmpick.record.table4 import format_table, table4

    session = read_session(args.session)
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
