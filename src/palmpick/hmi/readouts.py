"""What the page shows, as text, from the latest loop events: the paper's monitoring areas (2.8.3: palm
centre, stance, left/right, finger count, gesture, fingertip coordinates; the data sent and received)
and palmpick's additions (the arm, the target, why it holds). Pure functions of the event payloads (the
typed ones of control/payloads.py, the hand's JSON), so they are tested without a browser and the page
only places them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

from palmpick.control.payloads import (
    JointsAck,
    JointsCommand,
    JointsState,
    ModeChange,
    Payload,
    PickRefused,
    StateReport,
    StopReset,
    StopSet,
    Target,
)
from palmpick.hand.frame import FINGER_NAMES


def _vec(v: object) -> list[float] | None:
    if isinstance(v, list | tuple) and len(v) == 3 and all(isinstance(x, int | float) for x in v):
        return [float(x) for x in v]
    return None


def _first(p: dict[str, Any], *keys: str) -> Any:  # a JSON value of the hand's payloads
    for k in keys:
        if k in p and p[k] is not None:
            return p[k]
    return None


def _fmt3(v: Sequence[float] | None, nd: int = 1) -> str:
    if v is None:
        return "—"
    return "(" + ", ".join(f"{x:.{nd}f}" if math.isfinite(x) else "nan" for x in v) + ")"


def stance(normal: Sequence[float] | None, grab: float | None = None) -> str:
    """The hand's stance from its palm normal (Leap: +y up) and grab strength."""
    if normal is None:
        return "—"
    ny = normal[1]
    face = "palm down" if ny < -0.7 else "palm up" if ny > 0.7 else "palm sideways"
    if grab is not None and grab > 0.8:
        return face + ", fist"
    return face + ", open" if grab is not None else face


def hand_from_leap_frame(frame: dict[str, Any] | None, side: str = "right") -> dict[str, Any] | None:
    """The steering hand of a raw Leap JSON frame ("hand/frame"), in hand_monitor's terms: the only hand,
    or the one of `side` when there are several (as palmpick.hand.steering.steering_hand chooses)."""
    if not frame or not isinstance(frame.get("hands"), list) or not frame["hands"]:
        return None
    hands = [h for h in frame["hands"] if isinstance(h, dict)]
    if not hands:
        return None
    hand = hands[0] if len(hands) == 1 else next((h for h in hands if h.get("type") == side), hands[0])
    fingers = [
        {
            "type": p.get("type", -1),
            "id": p.get("id"),
            "tip": p.get("tipPosition"),
            "extended": p.get("extended"),
        }
        for p in frame.get("pointables", [])
        if isinstance(p, dict) and p.get("handId") == hand.get("id")
    ]
    return {
        "palm": hand.get("palmPosition"),
        "normal": hand.get("palmNormal"),
        "side": hand.get("type"),
        "confidence": hand.get("confidence"),
        "velocity": hand.get("palmVelocity"),
        "grab_strength": hand.get("grabStrength"),
        "fingers": fingers,
    }


def tracker_line(stats: dict[str, Any] | None) -> str | None:
    """The tracker's frame rate and what the tap detector's outlier stage rejected (control/loop.py puts
    them on "hand/raw", from PickTrigger.tracker_stats)."""
    if not stats or not isinstance(stats.get("tracker_hz"), int | float):
        return None
    rej = stats.get("rejected_per_s")
    total = stats.get("rejected")
    return (
        f"**Tracker**: {stats['tracker_hz']:.0f} fps · rejected {rej if rej is not None else '—'} frames/s"
        + (f" ({total} in all)" if isinstance(total, int) else "")
    )


def hand_monitor(
    raw: dict[str, Any] | None, last_gesture: str | None = None, tracker: dict[str, Any] | None = None
) -> str:
    """The hand monitoring area as markdown."""
    if not raw or _vec(_first(raw, "palm", "palm_mm", "palm_position", "palmPosition")) is None:
        return "**Hand**: none in view" + (f"  \n**Gesture**: {last_gesture}" if last_gesture else "")
    palm = _vec(_first(raw, "palm", "palm_mm", "palm_position", "palmPosition"))
    fingers = raw.get("fingers") or []
    extended = [f for f in fingers if isinstance(f, dict) and f.get("extended") in (True, None)]
    side = raw.get("side") or "unknown"
    conf = raw.get("confidence")
    vel = _vec(_first(raw, "velocity", "palm_velocity", "palmVelocity"))
    speed = math.sqrt(sum(v * v for v in vel)) if vel is not None else None
    lines = [
        f"**Palm centre** (mm): {_fmt3(palm)}",
        f"**Palm velocity**: {speed:.0f} mm/s {_fmt3(vel, 0)}"
        if speed is not None
        else "**Palm velocity**: —",
        f"**Stance**: {stance(_vec(_first(raw, 'normal', 'palm_normal', 'palmNormal')), raw.get('grab_strength'))}",
        f"**Hand**: {side}" + (f", confidence {conf:.2f}" if isinstance(conf, int | float) else ""),
        f"**Fingers**: {len(extended)} extended of {len(fingers)}",
        f"**Gesture**: {last_gesture or 'none'}",
    ]
    tl = tracker_line(tracker)
    if tl:
        lines.insert(5, tl)
    for f in fingers:
        if not isinstance(f, dict):
            continue
        t = f.get("type", -1)
        name = FINGER_NAMES[t] if isinstance(t, int) and 0 <= t < 5 else f"id {f.get('id', '?')}"
        lines.append(f"- {name}: {_fmt3(_vec(_first(f, 'tip', 'tip_mm', 'tip_position', 'tipPosition')))}")
    head = 7 if tl else 6
    return "  \n".join(lines[:head]) + (
        "\n\n**Fingertips** (mm)\n\n" + "\n".join(lines[head:]) if lines[head:] else ""
    )


def arm_monitor(command: JointsCommand | None, state: JointsState | None, target: Target | None) -> str:
    """Joint angles (D-H deg, eq. 1), the target and why the arm holds."""

    def joints(p: JointsCommand | JointsState | None) -> str:
        if p is None:
            return "—"
        return ", ".join(f"θ{i + 1} {x:7.2f}°" for i, x in enumerate(p.joints_deg))

    lines = [f"**Measured**: {joints(state)}", f"**Commanded**: {joints(command)}"]
    if command is not None:
        lines.append(f"**Speed**: {command.speed_deg_s:.0f} °/s")
    if target is not None:
        lines.append(
            f"**Target** (m): {_fmt3(target.target_m, 3)}" + ("" if target.reachable else " — unreachable")
        )
        if target.reason:
            lines.append(f"**Hold**: {target.reason}")
    if state is not None:
        if state.pick_phase:
            lines.append(f"**Pick phase**: {state.pick_phase}")
        if isinstance(state, StateReport):
            lines.append(f"**Picks done**: {state.picks_done}")
    return "  \n".join(lines)


def status_line(mode: ModeChange | None, safety: Payload | None, robot: str, hand: str) -> str:
    m = mode.mode if mode is not None else "?"
    collab = mode is not None and mode.collaborative
    out = f"**Mode**: {m} · collaborative {'on' if collab else 'off'} · robot: {robot} · hand: {hand}"
    if isinstance(safety, PickRefused):
        out += f"  \n**Safety**: {safety.reason}"
    return out


def stop_banner(stop: Payload | None, mode: ModeChange | None) -> str:
    """The latched stop as a state with its cause (control/loop.py, the "stop" topic), or the idle hold a
    Reset left; empty otherwise."""
    m = mode.mode if mode is not None else None
    if isinstance(stop, StopSet) or m == "stopped":
        cause = stop.cause if isinstance(stop, StopSet) else None
        return (
            f"**STOPPED (latched)**: {cause or 'stopped'}.  \n"
            "Nothing moves until **Reset stop** is pressed and confirmed; the reset moves nothing, then "
            "pick a mode."
        )
    if m == "idle":
        by = stop.by if isinstance(stop, StopReset) else None
        return f"**Stop reset**{f' by {by}' if by else ''}: idle, the arm holds where it is. Pick a mode."
    return ""


def serial_log(lines: Iterable[tuple[int, str]], empty: str = "(nothing yet)") -> str:
    """The 'data sending' / 'data receiving' areas: the last lines, newest last, as a code block."""
    body = "\n".join(f"{ts / 1e6:10.3f}  {line}" for ts, line in lines)
    return f"```\n{body}\n```" if body else empty


def serial_line(payload: dict[str, Any]) -> str:
    """One serial event's text, whatever key the link layer used."""
    v = _first(payload, "line", "text", "data", "bytes_hex")
    if isinstance(v, str):
        return v.rstrip("\r\n")
    return str(payload)


def _angles(q: Sequence[float]) -> str:
    return " ".join(f"{float(x):7.2f}" for x in q)


def command_line(cmd: JointsCommand) -> str:
    """A joints/command event as one line of the "data sent" area: the D-H angles (deg) and speed."""
    line = f"joints {_angles(cmd.joints_deg)} at {cmd.speed_deg_s:.0f} deg/s"
    if cmd.held:
        line += f" (held: {cmd.reason or '?'})"
    return line


def ack_line(ack: JointsAck) -> str:
    """A joints/ack event as one line of the "data received" area: its sequence number, the measured
    angles, the response time and any servo error bits."""
    line = f"ack {ack.seq} joints {_angles(ack.joints_deg)} in {ack.response_ms:.1f} ms"
    errors = [b for b in ack.error_bits if b]
    if errors:
        line += " errors " + ",".join(str(b) for b in errors)
    return line


def mission_report(report: dict[str, Any]) -> tuple[str, str]:
    """The demo's report (robots/sim/mission.py MissionReport.as_json) as the page shows it once the
    mission is over: a summary line, and the per-fruit table of the paper's operational test (Table 4)."""
    summary = (
        f"**Mission over**: picked {report.get('picked')}/{report.get('fruits')}, in the basket "
        f"{report.get('in_basket')}, limit violations {report.get('limit_violations')}, "
        f"{float(report.get('sim_seconds') or 0):.1f} s simulated in {float(report.get('wall_seconds') or 0):.1f} s. "
        "Nothing runs any more (the arm is parked); the page stays until the demo is ended."
    )
    rows = [
        "| fruit | targeting s | double tap ms | response ms | picked | in basket |",
        "|---|---|---|---|---|---|",
    ]
    for f in report.get("per_fruit") or []:
        cells = [f.get("targeting_s"), f.get("double_tap_ms"), f.get("response_ms")]
        txt = ["-" if c is None else f"{c:.3f}" if i != 1 else f"{c:.0f}" for i, c in enumerate(cells)]
        rows.append(
            f"| {f.get('fruit', '?')} | {txt[0]} | {txt[1]} | {txt[2]} | {'yes' if f.get('picked') else 'no'} | "
            f"{'yes' if f.get('in_basket') else 'no'} |"
        )
    if len(rows) == 2:
        rows.append("| (no fruit) | | | | | |")
    return summary, "\n".join(rows)
