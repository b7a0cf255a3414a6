"""The self-check window (paper 2.8.3, Fig. 13): communication, Leap data, operating range, manipulator
motion, each judged from what the loop has published in the last seconds."""

from __future__ import annotations

from dataclasses import dataclass

from palmpick.arm.model import ArmModel
from palmpick.control.payloads import JointsAck, JointsCommand, JointsState, Target
from palmpick.hmi.state import View

STALE_S = 2.0  # no acknowledgement / no hand frame for this long: that unit fails the check
TRACK_TOL_DEG = 5.0  # measured vs commanded, once the arm has had time to get there
MIN_HAND_HZ = 10.0  # the Leap streams at 30-120 fps; below this the filter and tap detector starve


@dataclass(frozen=True)
class CheckItem:
    name: str
    ok: bool
    detail: str


def self_check(view: View, arm: ArmModel, now: float) -> list[CheckItem]:
    items = []
    # a joints/command event is published after the robot acknowledged it (control/loop.py _send), so
    # either topic proves the robot answers
    ages = [a for a in (view.age_s("joints/state", now), view.age_s("joints/command", now)) if a is not None]
    age = min(ages) if ages else None
    state = view.event("joints/state", JointsState)
    ack = view.event("joints/ack", JointsAck)  # the last command's acknowledgement: the robot's response
    resp = ack.response_ms if ack is not None else None
    items.append(
        CheckItem(
            "communication",
            age is not None and age <= STALE_S,
            "no reply from the robot yet"
            if age is None
            else f"last reply {age:.1f} s ago" + (f", response {resp:.1f} ms" if resp is not None else ""),
        )
    )
    hages = [a for a in (view.age_s("hand/frame", now), view.age_s("hand/raw", now)) if a is not None]
    hage = min(hages) if hages else None
    items.append(
        CheckItem(
            "Leap data",
            hage is not None and hage <= STALE_S and view.hand_rate_hz >= MIN_HAND_HZ,
            "no hand frames yet"
            if hage is None
            else f"{view.hand_rate_hz:.0f} frames/s, last {hage:.1f} s ago",
        )
    )
    lim = arm.limits_deg
    target = view.event("target", Target)
    if state is not None:
        q = state.joints_deg
        inside = all(lim[i][0] - 1e-6 <= q[i] <= lim[i][1] + 1e-6 for i in range(4))
        detail = "joints within their limits" if inside else "a joint is outside its limits"
        if target is not None and not target.reachable:
            detail += f"; target unreachable ({target.reason or '?'})"
        items.append(CheckItem("operating range", inside, detail))
    else:
        items.append(CheckItem("operating range", False, "no joint state yet"))
    command = view.event("joints/command", JointsCommand)
    cage = view.age_s("joints/command", now)
    if state is not None and command is not None:
        err = max(abs(a - b) for a, b in zip(state.joints_deg, command.joints_deg, strict=True))
        settled = cage is not None and cage > 1.0  # a fresh command is still being driven toward
        ok = err <= TRACK_TOL_DEG or not settled
        items.append(CheckItem("manipulator motion", ok, f"measured vs commanded: {err:.1f}° max"))
    else:
        items.append(CheckItem("manipulator motion", False, "no command / state yet"))
    return items


def format_check(items: list[CheckItem]) -> str:
    # words, not emoji: a console without an emoji font draws those as empty boxes
    return "  \n".join(f"{'PASS' if i.ok else 'FAIL'} **{i.name}**: {i.detail}" for i in items)
