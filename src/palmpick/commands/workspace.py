"""palmpick workspace --plot FILE: Fig. 10, the reachable region and the working sector ring."""

from __future__ import annotations

import argparse

from palmpick.commands._common import add_config_option, emit, image_file


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--plot", metavar="FILE.png", type=image_file, required=True)
    p.add_argument("--json", action="store_true", help="also print the count of unreachable region samples")
    add_config_option(p)


def run(args: argparse.Namespace) -> int:
    from palmpick.arm.plots import plot_workspace
    from palmpick.arm.workspace import PAPER_RING, sample
    from palmpick.config import load_config

    arm = load_config(args.config).arm
    ws = sample(arm)
    plot_workspace(arm, ws, PAPER_RING, args.plot)
    summary = {
        "plot": args.plot,
        "region_samples": ws.region_samples,
        "unreachable": len(ws.unreachable_rz),
        "unreachable_r_m": [float(ws.unreachable_rz[:, 0].min()), float(ws.unreachable_rz[:, 0].max())]
        if len(ws.unreachable_rz)
        else None,
        "unreachable_z_m": [float(ws.unreachable_rz[:, 1].min()), float(ws.unreachable_rz[:, 1].max())]
        if len(ws.unreachable_rz)
        else None,
    }
    if args.json:
        emit(summary)
    else:
        print(
            f"wrote {args.plot}: {summary['unreachable']} of {summary['region_samples']} samples of the "
            f"working region have no level-gripper solution"
        )
    return 0
