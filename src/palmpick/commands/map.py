"""palmpick map X Y Z [--json]: a Leap palm position (mm) through eq. 28 to the arm's target, and its IK."""

from __future__ import annotations

import argparse

from palmpick.commands._common import add_config_option, emit, finite_float


def add_arguments(p: argparse.ArgumentParser) -> None:
    # three positionals, not nargs=3 with a tuple metavar: argparse cannot print a usage line for that
    for axis in "XYZ":
        p.add_argument(axis.lower(), metavar=axis, type=finite_float, help=f"palm {axis} in Leap mm")
    p.add_argument("--json", action="store_true", help="one JSON object")
    add_config_option(p)


def run(args: argparse.Namespace) -> int:
    from palmpick.arm.selection import solve
    from palmpick.config import load_config
    from palmpick.mapping import Mapper

    args.xyz = [args.x, args.y, args.z]
    cfg = load_config(args.config)
    m = Mapper(cfg.mapping).map(args.xyz)
    ik = solve(cfg.arm, m.target_m)
    # The contract's keys, plus whether the arm can get there: a target with no solution is not forced.
    out = m.as_json() | {
        "outside_mm": m.outside_mm,
        "joints_deg": None if ik.joints_deg is None else [float(v) for v in ik.joints_deg],
        "reachable": ik.joints_deg is not None,
        "reason": ik.reason,
    }
    if args.json:
        emit(out)
        return 0
    flags = "".join(a for a, c in zip("xyz", m.clamped, strict=True) if c)
    print(
        f"palm ({args.xyz[0]:.1f}, {args.xyz[1]:.1f}, {args.xyz[2]:.1f}) mm -> theta {m.theta_deg:.2f} deg, "
        f"r {m.r_m:.4f} m, z {m.z_m:.4f} m" + (f" (clamped {flags})" if flags else "")
    )
    x, y, z = m.target_m
    if ik.joints_deg is None:
        print(f"target ({x:.4f}, {y:.4f}, {z:.4f}) m: unreachable ({ik.reason})")
    else:
        print(
            f"target ({x:.4f}, {y:.4f}, {z:.4f}) m -> joints ({', '.join(f'{v:.2f}' for v in ik.joints_deg)}) deg"
        )
    return 0
