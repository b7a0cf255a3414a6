"""palmpick ik X Y Z [--prev T1 T2 T3 T4] [--pitch DEG] [--json]; or `palmpick ik --json -` for stdin lines."""

from __future__ import annotations

import argparse
import math
import sys

from palmpick.commands._common import add_config_option, emit, finite_float, float_in
from palmpick.errors import UsageError

LOGS = False  # every answer and every error is printed: the CLI sets up logging only for -v


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "xyz", nargs="*", help="X Y Z in metres in frame {0}, or - to read 'x y z' lines from stdin"
    )
    p.add_argument(
        "--prev", nargs=4, type=finite_float, metavar=("T1", "T2", "T3", "T4"), help="previous D-H angles"
    )
    # theta234 is an angle: [-180, 180] covers every pitch once (eq. 22 keeps it at 0, the level gripper)
    p.add_argument(
        "--pitch",
        type=float_in(-180.0, 180.0),
        default=0.0,
        help="gripper pitch theta234 in degrees, -180..180 (0 = level)",
    )
    p.add_argument("--json", action="store_true", help="one JSON object per target")
    add_config_option(p)


def _parse_xyz(words: list[str]) -> tuple[float, float, float]:
    if len(words) != 3:
        raise ValueError(f"expected 3 numbers 'x y z', got {len(words)}")
    try:
        xyz = tuple(float(w) for w in words)
    except ValueError:
        raise ValueError(f"not numbers: {' '.join(words)!r}") from None
    if not all(math.isfinite(v) for v in xyz):
        raise ValueError("coordinates must be finite numbers")
    return xyz  # type: ignore[return-value]


def _show(result, as_json: bool) -> None:
    if as_json:
        emit(result.to_json())
        return
    x, y, z = result.target_m
    if result.joints_deg is None:
        print(f"({x:.4f}, {y:.4f}, {z:.4f}) m: no solution ({result.reason})")
    else:
        q = ", ".join(f"{v:.2f}" for v in result.joints_deg)
        print(f"({x:.4f}, {y:.4f}, {z:.4f}) m -> theta = ({q}) deg [{result.branch}]")
    for r in result.rejected:
        q = "-" if r.joints_deg is None else "(" + ", ".join(f"{v:.1f}" for v in r.joints_deg) + ")"
        print(f"    rejected {r.branch:18s} {q:32s} {r.reason}")


def run(args: argparse.Namespace) -> int:
    if args.xyz != ["-"]:
        try:
            xyz = _parse_xyz(args.xyz)
        except ValueError as exc:
            raise UsageError(f"{exc} (or - to read them from stdin)") from None
    from palmpick.arm.selection import solve
    from palmpick.config import load_config

    arm = load_config(args.config).arm
    if args.xyz == ["-"]:
        prev = args.prev
        for line in sys.stdin:
            text = line.strip()
            if not text:
                continue
            try:
                xyz = _parse_xyz(text.replace(",", " ").split())
            except ValueError as exc:
                shown = text if len(text) <= 200 else text[:200] + "..."  # a binary line is not echoed whole
                if args.json:
                    emit({"input": shown, "error": str(exc)})
                else:
                    print(f"{shown!r}: {exc}")
                continue
            result = solve(arm, xyz, prev, args.pitch)
            _show(result, args.json)
            # a stream is a path: each answer is the previous state of the next (step 4, smoothness)
            if result.joints_deg is not None:
                prev = result.joints_deg
        return 0
    result = solve(arm, xyz, args.prev, args.pitch)
    _show(result, args.json)
    return 0 if result.joints_deg is not None else 1
