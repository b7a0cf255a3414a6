"""The status bar: the robot's state at a glance, from the latest loop events.

Connected or not, the mode, the pick phase (robots/base.py's phases), what holds the arm and why (the
safety gate's reason on the last command, a refusal), the link's health (the age of the robot's last
answer, the last acknowledgement's response time, the servos' error bits: the Protocol 1.0 status
packet's error byte, e-manual "Status Packet"), and the hand's frame rate. Pure functions of the
interface state, tested without a browser.
"""

from __future__ import annotations

from typing import Any

from palmpick.hmi.state import View

LINK_STALE_S = 1.0  # no acknowledgement for this long while connected: the link is shown as silent


def _mode(mode: dict[str, Any] | None) -> str:
    m = (mode or {}).get("mode", "?")
    collab = (mode or {}).get("collaborative")
    return f"**Mode**: {m} · collaborative {'on' if collab else 'off'}"


def holds(view: View) -> str:
    """What holds the arm now: the last command's hold reason, a stop, or the last refusal."""
    mode = (view.payload("mode") or {}).get("mode")
    if mode == "stopped":
        return "stopped (latched)"
    if mode == "idle":
        return "idle after a reset: the arm holds until a mode is picked"
    cmd = view.payload("joints/command") or {}
    reasons = []
    if cmd.get("held"):
        reasons.append(str(cmd.get("reason") or "held"))
    safety = view.payload("safety") or {}
    if safety.get("refused"):
        reasons.append(f"refused {safety['refused']}: {safety.get('reason', '?')}")
    return "; ".join(reasons) if reasons else "none"


def link_health(view: View, now: float) -> str:
    """The robot's last answer, an acknowledgement or a state reading (during a pick the robot runs the
    sequence itself and the host sends no commands, so only its states come back), and the last
    acknowledgement's response time and servo error bits."""
    ages = [a for a in (view.age_s("joints/ack", now), view.age_s("joints/state", now)) if a is not None]
    if not ages:
        return "no reply yet"
    age = min(ages)
    ack = view.payload("joints/ack") or {}
    resp = ack.get("response_ms")
    errors = [int(b) for b in ack.get("error_bits") or [] if isinstance(b, int | float) and b]
    out = "OK" if age <= LINK_STALE_S else f"SILENT for {age:.1f} s"
    out += f", last reply {age:.2f} s ago"
    if isinstance(resp, int | float):
        out += f", response {resp:.1f} ms"
    if errors:
        out += f", servo error bits {', '.join(f'0x{b:02x}' for b in errors)}"
    return out


def status_bar(view: View, robot_name: str, connected: bool, hand_name: str, now: float) -> str:
    state = view.payload("joints/state") or {}
    phase = state.get("pick_phase") or state.get("phase")
    if connected:
        lines = [f"**Robot**: connected: {robot_name}", _mode(view.payload("mode"))]
        lines.append(f"**Pick phase**: {phase or '—'}")
        lines.append(f"**Holds**: {holds(view)}")
        lines.append(f"**Link**: {link_health(view, now)}")
    else:
        # after a Disconnect nothing of the old robot is shown as if it were still there
        lines = [
            f"**Robot**: NOT CONNECTED ({robot_name.removeprefix('not connected').strip(' ()') or 'none'}):"
            " the arm is not drawn; Communication connects one",
            _mode(view.payload("mode")),
        ]
    lines.append(f"**Hand**: {hand_name}, {view.hand_rate_hz:.0f} frames/s")
    return "  \n".join(lines)
