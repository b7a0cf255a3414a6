"""The parameters the board gets at connect ('p' lines) from the robot config, and the hash it answers with.

The firmware keeps a table of keys (firmware/core/params.cpp, in this order); its hash is FNV-1a 32 over
"key=value\\n" for every key in table order. The host sends every key, so it can compute the same hash and
know the board runs exactly this config: a firmware whose table differs answers another hash.
Angles are servo angles in 0.01 deg (the config's calibration applied here, on the host); speeds 0.01 deg/s.
"""

from __future__ import annotations

import math

from palmpick.config import RobotConfig
from palmpick.link.codec import LINE_MAX, encode

# firmware/core/params.cpp kParamDefs order
PARAM_KEYS = (
    "id1", "id2", "id3", "id4",
    "mdl1", "mdl2", "mdl3", "mdl4",
    "lo1", "lo2", "lo3", "lo4",
    "hi1", "hi2", "hi3", "hi4",
    "rdy1", "rdy2", "rdy3", "rdy4",
    "bsk1", "bsk2", "bsk3", "bsk4",
    "vmax", "vmode", "wdt_ms",
    "grip_open", "grip_shut", "twist_home", "twist_turn",
    "t_close", "t_cut", "t_twist", "t_release",
    "knife_max", "arrive", "t_move_max",
    "via2", "via3", "via4", "via_on",
    "baud", "cfg", "pins",
)  # fmt: skip

DEFAULT_WATCHDOG_MS = 500


def servo_cdeg(cfg: RobotConfig, joints_deg) -> list[int]:
    """D-H degrees -> servo angles in 0.01 deg (servo_deg = sign * (theta - offset), arm/model.py)."""
    return [round(j.to_servo_deg(float(t)) * 100) for j, t in zip(cfg.arm.joints, joints_deg, strict=True)]


def dh_deg(cfg: RobotConfig, servo_cdeg_values) -> tuple[float, ...]:
    return tuple(j.from_servo_deg(v / 100.0) for j, v in zip(cfg.arm.joints, servo_cdeg_values, strict=True))


def board_params(cfg: RobotConfig, watchdog_ms: int = DEFAULT_WATCHDOG_MS) -> dict[str, int]:
    arm, pick = cfg.arm, cfg.pick
    p: dict[str, int] = {}
    for i, j in enumerate(arm.joints, start=1):
        p[f"id{i}"] = j.id
        p[f"mdl{i}"] = j.servo.model_number
        a, b = j.to_servo_deg(j.limits_deg[0]), j.to_servo_deg(j.limits_deg[1])
        lo, hi = min(a, b), max(a, b)
        # round inward: the board's limit is never wider than the config's
        p[f"lo{i}"] = math.ceil(round(lo * 100, 6))
        p[f"hi{i}"] = math.floor(round(hi * 100, 6))
    ready = pick.ready_pose_deg if pick.ready_pose_deg is not None else arm.zero_pose_deg
    for i, v in enumerate(servo_cdeg(cfg, ready), start=1):
        p[f"rdy{i}"] = v
    for i, v in enumerate(servo_cdeg(cfg, pick.drop_pose_deg), start=1):
        p[f"bsk{i}"] = v
    moving = getattr(cfg.safety, "moving_speed_deg_s", pick.carry_speed_deg_s)
    top = float(min(arm.max_speed_deg_s))
    vmode = min(pick.carry_speed_deg_s, top)
    p["vmax"] = round(min(max(moving, vmode), top) * 100)
    p["vmode"] = round(vmode * 100)
    p["wdt_ms"] = int(watchdog_ms)
    p["grip_open"] = pick.gripper_open_us
    p["grip_shut"] = pick.gripper_closed_us
    p["twist_home"] = pick.twist_neutral_us
    p["twist_turn"] = pick.twist_twisted_us
    p["t_close"] = pick.close_ms
    p["t_cut"] = pick.cut_ms
    p["t_twist"] = pick.twist_ms
    p["t_release"] = pick.release_ms
    p["knife_max"] = pick.knife_max_on_ms
    p["arrive"] = max(10, round(pick.arrive_tol_deg * 100))
    p["t_move_max"] = pick.move_timeout_ms
    if pick.carry_via_deg is not None:
        via = servo_cdeg(cfg, (pick.drop_pose_deg[0], *pick.carry_via_deg))
        p["via2"], p["via3"], p["via4"], p["via_on"] = via[1], via[2], via[3], 1
    else:
        p["via2"] = p["via3"] = p["via4"] = p["via_on"] = 0
    p["baud"] = cfg.bus.baud
    p["cfg"] = int(cfg.hash[:7], 16)
    p["pins"] = cfg.board.wiring  # the board refuses another wiring than its image's (board_config.py)
    assert tuple(p) == PARAM_KEYS or set(p) == set(PARAM_KEYS)
    return {k: p[k] for k in PARAM_KEYS}


def params_hash(values: dict[str, int]) -> int:
    """FNV-1a 32 over "key=value\\n" in the firmware's table order (firmware/core/params.cpp)."""
    h = 2166136261
    for key in PARAM_KEYS:
        for b in f"{key}={values[key]}\n".encode():
            h = ((h ^ b) * 16777619) & 0xFFFFFFFF
    return h


def param_lines(values: dict[str, int], first_seq: int) -> list[tuple[int, bytes]]:
    """Packs the pairs into 'p' lines of at most 8 pairs and LINE_MAX characters."""
    lines: list[tuple[int, bytes]] = []
    chunk: dict[str, int] = {}
    seq = first_seq
    for k, v in values.items():
        trial = {**chunk, k: v}
        if len(trial) > 8 or len(encode("p", seq, pairs=trial)) - 1 > LINE_MAX:
            lines.append((seq, encode("p", seq, pairs=chunk)))
            seq = seq % 65535 + 1
            trial = {k: v}
        chunk = trial
    if chunk:
        lines.append((seq, encode("p", seq, pairs=chunk)))
    return lines
