"""Bring-up of a new arm on the direct bus: find the servos, give them ids and one baud, return delay 0, angle
limits and max torque from the robot config, then calibrate each joint's offset into the robot TOML.

Factory settings differ per model: an MX-28 ships as id 1 at 57,600 bps, an AX-12A as id 1 at 1 Mbps, both
with a 500 us Return Delay Time (e-manual). Connect new servos one at a time to give each its id.
Calibration follows GELLO: Protocol 1.0 servos have no homing-offset register, so each joint's offset and
sign live in the config (servo_deg = sign * (theta_dh - offset_deg), arm/model.py).
"""

from __future__ import annotations

import logging
import re
import tomllib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from palmpick.config import RobotConfig
from palmpick.errors import ConfigError
from palmpick.robots.dynamixel.protocol1 import baud_register, register_baud
from palmpick.robots.dynamixel.sdk_bus import BusError, SdkBus

log = logging.getLogger(__name__)

# The rates worth trying, most likely first: palmpick's 1 M, the MX-28's factory 57,600, then the rest of
# Dynamixel 1.0 rates that dynamixel-sdk can open (register values 1, 34, 16, 3, 207).
SCAN_BAUDS = (1_000_000, 57_600, 115_200, 500_000, 9_600)


@dataclass(frozen=True)
class Found:
    id: int
    model: str | None
    model_number: int
    baud: int
    return_delay_us: int


def scan(
    port: str,
    bauds: Iterable[int] = SCAN_BAUDS,
    ids: Iterable[int] = range(254),
    latency_ms: float = 16.0,
    retries: int = 1,
) -> list[Found]:
    """Pings every id at every baud (Protocol 1.0 has no broadcast ping that answers), 1 + retries times
    before calling an id empty: a full scan costs 254 x bauds x (1 + retries) packet timeouts."""
    found: list[Found] = []
    ids = list(ids)
    bus = None
    try:
        for baud in bauds:
            if bus is None:
                bus = SdkBus(port, baud, latency_ms)
            else:
                bus.set_baud(baud)
            for i in ids:
                hit = bus.ping(i, retries=retries)
                if hit is None:
                    continue
                model, number = hit
                rdt = 0
                if model is not None:
                    rdt = 2 * bus.read(i, bus.item(model, "return_delay_time"))[0]
                found.append(Found(i, model, number, baud, rdt))
                log.info("found id %d (%s) at %d bps", i, model or number, baud)
    finally:
        if bus is not None:
            bus.close()
    return found


def _model(bus: SdkBus, dxl_id: int) -> str:
    hit = bus.ping(dxl_id)
    if hit is None:
        raise BusError(f"no servo with id {dxl_id} at {bus.baud} bps")
    if hit[0] is None:
        raise BusError(f"id {dxl_id} is model number {hit[1]}, which palmpick has no control table for")
    return hit[0]


def set_id(bus: SdkBus, old: int, new: int) -> None:
    if not 0 <= new <= 253:
        raise ValueError(f"id {new} outside 0..253")
    model = _model(bus, old)
    if old != new and bus.ping(new) is not None:
        raise BusError(f"id {new} is already taken on this bus: two servos would answer")
    bus.write(old, bus.item(model, "id"), new)
    if bus.ping(new) is None:
        raise BusError(f"servo {old} did not come back as id {new}")


def set_baud(bus: SdkBus, dxl_id: int, bps: int) -> None:
    """Writes the Baud Rate register, then finds the servo again at its new rate (and leaves the bus there)."""
    value = baud_register(bps)
    model = _model(bus, dxl_id)
    bus.write(dxl_id, bus.item(model, "baud_rate"), value)
    bus.set_baud(bps)
    if bus.ping(dxl_id) is None:
        raise BusError(
            f"servo {dxl_id} does not answer at {bps} bps ({register_baud(value):.0f} bps) after the change"
        )


def set_return_delay(bus: SdkBus, dxl_id: int, us: int) -> None:
    if us % 2 or not 0 <= us <= 508:
        raise ValueError(f"return delay must be 0..508 us in steps of 2, got {us}")
    bus.write(dxl_id, bus.item(_model(bus, dxl_id), "return_delay_time"), us // 2)


def write_limits(bus: SdkBus, config: RobotConfig, max_torque: int = 1023) -> list[dict]:
    """CW/CCW Angle Limits from each joint's D-H limits (through its calibration) and Max Torque."""
    out = []
    for j in config.arm.joints:
        model = _model(bus, j.id)
        if model != j.servo.name:
            raise BusError(f"{j.name}: id {j.id} is an {model}, the config says {j.servo.name}")
        a, b = j.to_ticks(j.limits_deg[0]), j.to_ticks(j.limits_deg[1])
        cw, ccw = min(a, b), max(a, b)
        bus.write(j.id, bus.item(model, "torque_enable"), 0)  # EEPROM area: write with torque off
        bus.write(j.id, bus.item(model, "cw_angle_limit"), cw)
        bus.write(j.id, bus.item(model, "ccw_angle_limit"), ccw)
        bus.write(j.id, bus.item(model, "max_torque"), max_torque)
        out.append({"joint": j.name, "id": j.id, "cw_limit": cw, "ccw_limit": ccw, "max_torque": max_torque})
    return out


def bring_up_arm(port: str, config: RobotConfig, latency_ms: float = 16.0, max_torque: int = 1023) -> dict:
    """Every servo of the config: found at whatever baud, return delay 0, limits and max torque, then moved
    to the config's baud; finally checked all together at that baud."""
    target = config.bus.baud
    ids = [j.id for j in config.arm.joints]
    found = {f.id: f for f in scan(port, ids=ids, latency_ms=latency_ms, retries=2)}
    missing = [i for i in ids if i not in found]
    if missing:
        raise BusError(f"servos {missing} not found at any of {SCAN_BAUDS} bps on {port}")
    bus = SdkBus(port, target, latency_ms)
    try:
        for f in sorted(found.values(), key=lambda f: f.baud != target):
            bus.set_baud(f.baud)
            set_return_delay(bus, f.id, config.bus.return_delay_us)
            if f.baud != target:
                set_baud(bus, f.id, target)
        bus.set_baud(target)
        limits = write_limits(bus, config, max_torque)
    finally:
        bus.close()
    after = scan(port, bauds=[target], ids=ids, latency_ms=latency_ms, retries=2)
    if sorted(f.id for f in after) != sorted(ids):
        raise BusError(f"after bring-up only {[f.id for f in after]} answer at {target} bps")
    return {
        "before": [f.__dict__ for f in found.values()],
        "after": [f.__dict__ for f in after],
        "limits": limits,
    }


# -- calibration --------------------------------------------------------------------------------------------
def measure_offsets(
    bus: SdkBus, config: RobotConfig, reference_deg: Sequence[float], signs: Sequence[int] | None = None
) -> list[float]:
    """With the arm held at a known D-H pose (the zero mode: straight up, waist at the sector centre, D-H
    (90, 90, 0, 0)), each joint's offset is theta_ref - sign * servo_deg."""
    offsets = []
    for k, j in enumerate(config.arm.joints):
        sign = j.sign if signs is None else signs[k]
        if sign not in (1, -1):
            raise ValueError(f"sign of {j.name} must be 1 or -1, got {sign}")
        tick, _ = bus.read(j.id, bus.item(j.servo.name, "present_position"))
        servo_deg = j.servo.ticks_to_deg(tick)
        offsets.append(round(float(reference_deg[k]) - sign * servo_deg, 2))
    return offsets


_JOINT_HEADER = re.compile(r"^\s*\[\[\s*arm\.joints\s*\]\]\s*(#.*)?$")
_ANY_HEADER = re.compile(r"^\s*\[")


def write_calibration(text: str, offsets: Sequence[float], signs: Sequence[int] | None = None) -> str:
    """The robot TOML with each [[arm.joints]] block's offset_deg (and sign) replaced, comments kept."""
    lines = text.splitlines(keepends=True)
    blocks: list[tuple[int, int]] = []
    i = 0
    while i < len(lines):
        if _JOINT_HEADER.match(lines[i]):
            start = i
            i += 1
            while i < len(lines) and not _ANY_HEADER.match(lines[i]):
                i += 1
            blocks.append((start, i))
        else:
            i += 1
    if len(blocks) != len(offsets):
        raise ConfigError(
            "arm.joints", f"found {len(blocks)} [[arm.joints]] blocks for {len(offsets)} offsets"
        )
    out = list(lines)
    for k, (start, end) in reversed(list(enumerate(blocks))):
        block = out[start:end]
        for key, value in (
            ("offset_deg", f"{offsets[k]:.2f}"),
            ("sign", None if signs is None else str(signs[k])),
        ):
            if value is None:
                continue
            pat = re.compile(rf"^(\s*){key}\s*=\s*[^#\n]*?(\s*#.*)?$")
            for n, line in enumerate(block):
                m = pat.match(line.rstrip("\n"))
                if m:
                    block[n] = f"{m.group(1)}{key} = {value}{m.group(2) or ''}\n"
                    break
            else:
                insert = 1
                while (
                    insert < len(block)
                    and block[insert].strip()
                    and not block[insert].lstrip().startswith("#")
                ):
                    insert += 1
                block.insert(insert, f"{key} = {value}   # calibrated by palmpick bringup calibrate\n")
        out[start:end] = block
    new = "".join(out)
    RobotConfig.from_dict(tomllib.loads(new), "calibrated")  # validated before anyone writes it
    return new
