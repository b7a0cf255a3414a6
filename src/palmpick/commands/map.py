"""palmpick map X Y Z [--json]: a Leap palm position (mm) through eq. 28 to the arm's target, and its IK."""

from __future__ import annotations

import argparse
import math

from palmpick.arm.selection import solve
from palmpick.commands._common import add_config_option, emit
from palmpick.config import load_config
from palmpick.errors import PalmpickError
from palmpick.mapping import Mapper


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("map", help="Leap palm position (mm) -> waist angle, radius, height, target (eq. 28)")
    p.add_argument("xyz", nargs=3, type=float, metavar=("X", "Y", "Z"), help="palm position in Leap mm")
    p.add_argument("--json", action="store_true", help="one JSON object")
    add_config_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not all(math.isfinite(v) for v in args.xyz):
        raise PalmpickError(f"X Y Z must be finite numbers, got {args.xyz}")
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
