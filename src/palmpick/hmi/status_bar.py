"""The status bar: the robot's state at a glance, from the latest loop events.

Connected or not, the mode, the pick phase (robots/base.py's phases), what holds the arm and why (the
safety gate's reason on the last command, a refusal), the link's health (the age of the robot's last
answer, the last acknowledgement's response time, the servos' error bits: the Protocol 1.0 status
packet's error byte, e-manual "Status Packet"), the picking assist's mode and what it makes of the hand
(the fruit it takes as meant, the approach it finishes, a cancel and why), and the hand's frame rate. Pure
functions of the interface state, tested without a browser.
"""

from __future__ import annotations

from palmpick.control.payloads import (
    AssistState,
    Hold,
    JointsAck,
    JointsCommand,
    JointsState,
    ModeChange,
    PickRefused,
)
from palmpick.hmi.state import View

LINK_STALE_S = 1.0  # no acknowledgement for this long while connected: the link is shown as silent


def _mode(mode: ModeChange | None) -> str:
    m = mode.mode if mode is not None else "?"
    collab = mode.collaborative if mode is not None else False
    return f"**Mode**: {m} · collaborative {'on' if collab else 'off'}"


def holds(view: View) -> str:
    """What holds the arm now: the last command's hold reason, a stop, or the last refusal."""
    mode = view.event("mode", ModeChange)
    if mode is not None and mode.mode == "stopped":
        return "stopped (latched)"
    if mode is not None and mode.mode == "idle":
        return "idle after a reset: the arm holds until a mode is picked"
    reasons = []
    cmd = view.event("joints/command", JointsCommand)
    if cmd is not None and cmd.held:
        reasons.append(cmd.reason or "held")
    hold = view.event("safety", Hold)
    if hold is not None and hold.hold:
        reasons.append(hold.hold)
    refusal = view.event("safety", PickRefused)
    if refusal is not None:
        reasons.append(f"refused {refusal.refused}: {refusal.reason}")
    return "; ".join(dict.fromkeys(reasons)) if reasons else "none"


def link_health(view: View, now: float) -> str:
    """The robot's last answer, an acknowledgement or a state reading (during a pick the robot runs the
    sequence itself and the host sends no commands, so only its states come back), and the last
    acknowledgement's response time and servo error bits."""
    ages = [a for a in (view.age_s("joints/ack", now), view.age_s("joints/state", now)) if a is not None]
    if not ages:
        return "no reply yet"
    age = min(ages)
    ack = view.event("joints/ack", JointsAck)
    out = "OK" if age <= LINK_STALE_S else f"SILENT for {age:.1f} s"
    out += f", last reply {age:.2f} s ago"
    if ack is not None:
        out += f", response {ack.response_ms:.1f} ms"
        errors = [b for b in ack.error_bits if b]
        if errors:
            out += f", servo error bits {', '.join(f'0x{b:02x}' for b in errors)}"
    return out


def assist_line(state: AssistState | None, no_source: str | None = None) -> str:
    """The assist in words: its mode, the fruit it takes as meant with the intent's confidence, the
    approach it finishes once confirmed, or a cancel with its reason. `no_source`: why the robot gives
    the assist no fruit (a real arm without an RGB-D camera), said in place of "no fruit meant"."""
    if state is None:
        return "**Assist**: —"
    fruit = f"fruit {state.fruit}" if state.fruit is not None else "a fruit"
    if state.phase == "intent":
        return f"**Assist**: {fruit} meant ({100.0 * state.confidence:.0f} %)"
    if state.phase == "confirmed":
        return f"**Assist**: approaching {fruit}"
    if state.phase == "cancelled":
        return f"**Assist cancelled**: {(state.reason or 'no reason given').replace('_', ' ')}"
    if state.mode == "off":
        return "**Assist**: off"
    level = f", level {state.level:.2f}" if state.mode == "snap" else ""
    if no_source:
        return f"**Assist**: {state.mode}{level}: {no_source}"
    return f"**Assist**: {state.mode}{level}: no fruit meant"


def status_bar(
    view: View, robot_name: str, connected: bool, hand_name: str, now: float, no_fruit_source: str = ""
) -> str:
    state = view.event("joints/state", JointsState)
    phase = state.pick_phase if state is not None else None
    mode = view.event("mode", ModeChange)
    if connected:
        lines = [f"**Robot**: connected: {robot_name}", _mode(mode)]
        lines.append(f"**Pick phase**: {phase or '—'}")
        lines.append(f"**Holds**: {holds(view)}")
        lines.append(f"**Link**: {link_health(view, now)}")
    else:
        # after a Disconnect nothing of the old robot is shown as if it were still there
        lines = [
            f"**Robot**: NOT CONNECTED ({robot_name.removeprefix('not connected').strip(' ()') or 'none'}):"
            " the arm is not drawn; Communication connects one",
            _mode(mode),
        ]
    if connected:
        lines.append(assist_line(view.event("assist", AssistState), no_fruit_source or None))
    lines.append(f"**Hand**: {hand_name}, {view.hand_rate_hz:.0f} frames/s")
    return "  \n".join(lines)
