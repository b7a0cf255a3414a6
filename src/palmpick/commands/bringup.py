"""palmpick bringup: set up a new arm's servos on the direct Dynamixel bus (Protocol 1.0, e.g. a U2D2).

  scan          find every servo at every usual baud (MX-28 ship at 57,600 bps, AX-12A at 1 Mbps)
  set-id        give a servo a new id (connect one new servo at a time)
  set-baud      move a servo to another baud
  return-delay  set a servo's Return Delay Time (palmpick uses 0)
  limits        write each joint's angle limits and max torque from the robot config
  arm           all of it for the config's servos: return delay, limits, max torque, the config's baud
  calibrate     with the arm held at the zero pose (straight up, waist at the sector centre), record each
                joint's offset (and sign) into the robot TOML
One JSON object per line.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from palmpick.commands._common import (
    add_config_option,
    emit,
    float_in,
    input_file,
    input_path,
    int_in,
    protocol1_baud,
    return_delay_us,
)
from palmpick.errors import UsageError

PARSER = {"description": __doc__, "formatter_class": argparse.RawDescriptionHelpFormatter}
DXL_ID = int_in(0, 253)  # Protocol 1.0 ids; 254 (0xFE) is broadcast


def _sign(text: str) -> int:
    v = int_in(-1, 1)(text)
    if v == 0:
        raise argparse.ArgumentTypeError("a joint sign is +1 or -1, got 0")
    return v


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "action", choices=["scan", "set-id", "set-baud", "return-delay", "limits", "arm", "calibrate"]
    )
    p.add_argument("--port", required=True, help="the bus adapter, e.g. /dev/ttyUSB0")
    add_config_option(p)
    p.add_argument("--baud", type=protocol1_baud, help="the baud the servo is at now (default: the config's)")
    p.add_argument("--id", type=DXL_ID, help="the servo to change")
    p.add_argument("--new-id", type=DXL_ID)
    p.add_argument("--new-baud", type=protocol1_baud)
    p.add_argument("--us", type=return_delay_us, default=0, help="return delay in us (even, 0..508)")
    p.add_argument("--ids", type=_ids, default="0-253", help="ids to scan, e.g. 1-4 or 1,2,3")
    # Max Torque (address 14): 0..1023, 1023 = 100 %
    p.add_argument("--max-torque", type=int_in(0, 1023), default=1023)
    p.add_argument("--retries", type=int_in(0, 100), default=1, help="scan: pings per id beyond the first")
    p.add_argument(
        "--latency-ms",
        type=float_in(0.0, 1000.0, lo_open=True),
        default=16.0,
        help="USB latency of the adapter (U2D2: 16 or 1)",
    )
    p.add_argument(
        "--reference",
        type=float_in(-360.0, 360.0),
        nargs=4,
        metavar="DEG",
        help="calibration pose (D-H degrees)",
    )
    p.add_argument(
        "--signs", type=_sign, nargs=4, metavar="S", help="joint signs (+1/-1; default: the config's)"
    )
    p.add_argument(
        "--write", metavar="ROBOT.toml", type=input_path, help="calibrate: write the offsets into this file"
    )


def _ids(spec: str) -> list[int]:
    out: list[int] = []
    try:
        for part in spec.split(","):
            a, _, b = part.partition("-")
            out += list(range(int(a), int(b or a) + 1))
    except ValueError:
        raise argparse.ArgumentTypeError(f"ids are like 1-4 or 1,2,3, got {spec!r}") from None
    if not out or not all(0 <= i <= 253 for i in out):
        raise argparse.ArgumentTypeError(f"ids must be 0..253, got {spec!r}")
    return out


def run(args: argparse.Namespace) -> int:
    from palmpick.config import load_config

    if args.action in ("set-id", "set-baud", "return-delay") and args.id is None:
        raise UsageError(f"{args.action} needs --id")
    if args.action == "set-id" and args.new_id is None:
        raise UsageError("set-id needs --new-id")
    if args.action == "set-baud" and args.new_baud is None:
        raise UsageError("set-baud needs --new-baud")
    if args.write:
        if args.action != "calibrate":
            raise UsageError("--write goes with calibrate")
        input_file(args.write, "robot config")  # read, then written back with the offsets
    from palmpick.robots.dynamixel import bringup as bu
    from palmpick.robots.dynamixel.sdk_bus import SdkBus

    cfg = load_config(args.config)
    baud = args.baud or cfg.bus.baud
    if args.action == "scan":
        for f in bu.scan(args.port, ids=args.ids, latency_ms=args.latency_ms, retries=args.retries):
            emit(
                {
                    "id": f.id,
                    "model": f.model,
                    "model_number": f.model_number,
                    "baud": f.baud,
                    "return_delay_us": f.return_delay_us,
                }
            )
        return 0
    if args.action == "arm":
        emit(bu.bring_up_arm(args.port, cfg, args.latency_ms, args.max_torque))
        return 0
    bus = SdkBus(args.port, baud, args.latency_ms)
    try:
        if args.action == "set-id":
            bu.set_id(bus, args.id, args.new_id)
            emit({"id": args.new_id, "was": args.id, "baud": baud})
        elif args.action == "set-baud":
            bu.set_baud(bus, args.id, args.new_baud)
            emit({"id": args.id, "baud": args.new_baud, "was": baud})
        elif args.action == "return-delay":
            bu.set_return_delay(bus, args.id, args.us)
            emit({"id": args.id, "return_delay_us": args.us})
        elif args.action == "limits":
            for row in bu.write_limits(bus, cfg, args.max_torque):
                emit(row)
        elif args.action == "calibrate":
            reference = args.reference or [90.0, 90.0, 0.0, 0.0]  # zero mode, paper 2.8.2
            offsets = bu.measure_offsets(bus, cfg, reference, args.signs)
            emit(
                {
                    "reference_deg": reference,
                    "offset_deg": offsets,
                    "signs": args.signs or [j.sign for j in cfg.arm.joints],
                }
            )
            if args.write:
                path = Path(args.write)
                path.write_text(bu.write_calibration(path.read_text(), offsets, args.signs))
                emit({"written": str(path)})
    finally:
        bus.close()
    return 0
