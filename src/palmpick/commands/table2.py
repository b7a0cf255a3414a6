"""palmpick table2 [--json] [--plot FILE]: the paper's Table 2 beside palmpick's numbers."""

from __future__ import annotations

import argparse

from palmpick.commands._common import add_config_option, emit, image_file


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true")
    p.add_argument(
        "--plot", metavar="FILE.png", type=image_file, help="draw Fig. 5: the postures of both solutions"
    )
    add_config_option(p)


def _fmt(q) -> str:
    return "  ".join(f"{v:7.1f}" for v in q) if q is not None else "   (none)"


def run(args: argparse.Namespace) -> int:
    from palmpick.arm.table2 import compute, elbow_rotation_a_to_b
    from palmpick.config import load_config

    arm = load_config(args.config).arm
    rows = compute(arm)
    elbow = elbow_rotation_a_to_b(rows)
    if args.json:
        for r in rows:
            emit(
                {
                    "point": r.point,
                    "target_m": list(r.target_m),
                    "joints_deg": r.result.joints_deg,
                    "other_branch_deg": r.other,
                    "paper_optimised_deg": list(r.printed_optimised),
                    "paper_random_deg": list(r.printed_random),
                    "max_diff_deg": r.max_diff_deg,
                    "paper_optimised_fk_err_mm": r.printed_optimised_fk_err_mm,
                    "paper_random_fk_err_mm": r.printed_random_fk_err_mm,
                }
            )
        emit({"elbow_rotation_a_to_b_deg": elbow})
    else:
        print("Table 2, recomputed (D-H degrees theta1..theta4; paper values as printed)")
        for r in rows:
            x, y, z = r.target_m
            print(f"{r.point} ({x:+.2f}, {y:+.2f}, {z:+.2f}) m")
            print(f"   palmpick optimised  {_fmt(r.result.joints_deg)}")
            print(
                f"   paper optimised     {_fmt(r.printed_optimised)}   FK error {r.printed_optimised_fk_err_mm:6.1f} mm"
            )
            print(f"   palmpick other      {_fmt(r.other)}")
            print(
                f"   paper random        {_fmt(r.printed_random)}   FK error {r.printed_random_fk_err_mm:6.1f} mm"
            )
        print(
            f"elbow rotation A->B: optimised {elbow['optimised']:.1f} deg (paper {elbow['paper_optimised']}),"
            f" other branch {elbow['random']:.1f} deg (paper {elbow['paper_random']})"
        )
        print(
            "Printed slips (docs/paper-notes.md): A's optimised theta4 is +37.9, E's random theta4 is -116.4."
        )
    if args.plot:
        from palmpick.arm.plots import plot_table2

        plot_table2(arm, rows, args.plot)
        if not args.json:
            print(f"wrote {args.plot}")
    return 0
