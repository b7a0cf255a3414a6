"""What the control loop tells the world, and what the world may ask of it.

The loop publishes every stage of the data path as events (topic, device timestamp, payload); the
session recorder (record/) and the operator interface (hmi/) subscribe. The interface steers the loop
only through LoopControl. The payloads of the topics the interface and the recorder read are frozen
dataclasses (control/payloads.py), the others JSON-able dicts; `payloads.to_json` makes the JSON form
where an event leaves the process (the recording, Zenoh).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

from palmpick.control.payloads import Payload

# Topics and the payload keys each carries (units as in docs/architecture.md, "Units and frames": Leap mm for the hand, m and D-H deg
# for the arm).
TOPICS = {
    "hand/raw": "the steering hand as received: palm, fingers, side, confidence (Leap mm)",
    "hand/filtered": "palm after the filter chain (Leap mm)",
    "target": "target_m in frame {0}, clamped flags, reachable, reason",
    "joints/command": "joints_deg sent to the robot, speed_deg_s",
    "joints/state": "joints_deg measured, servo errors, pick phase",
    "serial/tx": "a line the host sent to the lower computer",
    "serial/rx": "a line the lower computer sent back",
    "tap": "a tap: fingers, hand id",
    "pick": "a pick trigger and, later, its result",
    "mode": "a mode change: zero / ready / drop, collaborative on/off, hold reasons",
    "safety": "a hold or a refusal and why",
    "stop": "the latched stop: latched with its cause, or cleared by the operator's reset (by whom)",
    "connection": "the robot the session drives: connected / disconnected / lost, its spec and name",
}

Listener = Callable[[str, int, Payload], None]


class EventBus:
    """Fan-out of loop events to listeners; a failing listener is removed, never stops the loop."""

    def __init__(self) -> None:
        self._listeners: list[Listener] = []

    def subscribe(self, listener: Listener) -> Callable[[], None]:
        self._listeners.append(listener)
        return lambda: self._listeners.remove(listener) if listener in self._listeners else None

    def publish(self, topic: str, timestamp_us: int, payload: Payload) -> None:
        for listener in list(self._listeners):
            try:
                listener(topic, timestamp_us, payload)
            except Exception:  # noqa: BLE001 - a broken viewer must not stop the arm
                import logging

                logging.getLogger(__name__).exception("listener %r failed; unsubscribed", listener)
                self._listeners.remove(listener)


class LoopControl(Protocol):
    """What an operator interface may ask of a running loop."""

    def set_mode(self, mode: str) -> None: ...  # a control/modes.py Mode the operator may ask for

    def set_collaborative(self, on: bool) -> None: ...

    def emergency_stop(self) -> None: ...

    # the operator's explicit Reset of a latched stop (control/loop.py); returns the cause it cleared
    def reset(self) -> str | None: ...

    def set_setting(self, key: str, value: object) -> None: ...  # moving speed, steering hand, trigger...

    def snapshot(self) -> dict[str, Payload]: ...  # the latest of every topic, for a newly opened page
