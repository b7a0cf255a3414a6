"""What the interface knows of the loop: the latest event of every topic and a little history, kept by an
EventBus listener. Thread-safe; the page reads a consistent copy at its own refresh rate, so a 60 Hz
loop never floods the browser."""

from __future__ import annotations

import copy
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TypeVar

from palmpick.control.payloads import (
    AssistState,
    Event,
    JointsAck,
    JointsCommand,
    Payload,
    PickTriggered,
    SettingChanged,
)
from palmpick.hmi.readouts import ack_line, command_line, serial_line

E = TypeVar("E", bound=Event)


@dataclass
class View:
    """A copy of the interface state at one instant."""

    latest: dict[str, tuple[int, Payload]] = field(default_factory=dict)  # topic -> (ts_us, payload)
    received_at: dict[str, float] = field(default_factory=dict)  # topic -> host monotonic s of last event
    tx: list[tuple[int, str]] = field(default_factory=list)
    rx: list[tuple[int, str]] = field(default_factory=list)
    # "serial": the lines on the lower computer's link; "calls": a robot without a line (the simulator,
    # a Dynamixel bus driven from the host): the commands it was given and the acknowledgements it returned
    traffic: str = "serial"
    last_gesture: str | None = None
    hand_rate_hz: float = 0.0  # hand frames per second over the last second (raw frames, else the palm)
    counts: dict[str, int] = field(default_factory=dict)
    version: int = 0

    def payload(self, topic: str) -> Payload | None:
        item = self.latest.get(topic)
        return item[1] if item else None

    def event(self, topic: str, kind: type[E]) -> E | None:
        """The topic's payload as the typed event `kind` (control/payloads.py), or None when there is none
        (or it is another kind: "pick" is a trigger or an end, "safety" a hold or a refusal)."""
        p = self.payload(topic)
        return p if isinstance(p, kind) else None

    def json(self, topic: str) -> dict[str, Any] | None:
        """The payload of a topic that carries JSON dicts (the hand's, the taps', the serial lines'); None
        when there is none, or when the topic's payload is a typed event (read it with `payload`)."""
        p = self.payload(topic)
        return p if isinstance(p, dict) else None

    def age_s(self, topic: str, now: float) -> float | None:
        t = self.received_at.get(topic)
        return None if t is None else now - t


class InterfaceState:
    """EventBus listener keeping the latest of everything; `view()` for a consistent copy."""

    def __init__(self, log_lines: int = 14, clock: Callable[[], float] = time.monotonic) -> None:
        self._lock = threading.Lock()
        self._clock = clock
        self._v = View()
        self._tx: deque[tuple[int, str]] = deque(maxlen=log_lines)
        self._rx: deque[tuple[int, str]] = deque(maxlen=log_lines)
        self._calls_tx: deque[tuple[int, str]] = deque(maxlen=log_lines)
        self._calls_rx: deque[tuple[int, str]] = deque(maxlen=log_lines)
        self._hand_times: deque[float] = deque(maxlen=240)  # the loop's steering palm (only while tracking)
        self._frame_times: deque[float] = deque(maxlen=240)  # the source's raw frames, when published

    def __call__(self, topic: str, timestamp_us: int, payload: Payload) -> None:
        now = self._clock()
        if isinstance(payload, SettingChanged):
            topic = "mode/setting"  # control/loop.py reports a changed setting on "mode" too
        with self._lock:
            v = self._v
            v.latest[topic] = (timestamp_us, payload)
            v.received_at[topic] = now
            v.counts[topic] = v.counts.get(topic, 0) + 1
            v.version += 1
            if isinstance(payload, PickTriggered):
                v.last_gesture = "double tap → pick"
            elif isinstance(payload, JointsCommand):
                self._calls_tx.append((timestamp_us, command_line(payload)))
            elif isinstance(payload, JointsAck):
                self._calls_rx.append((timestamp_us, ack_line(payload)))
            elif not isinstance(payload, dict):
                pass  # the other typed events only update `latest`
            elif topic == "serial/tx":
                self._tx.append((timestamp_us, serial_line(payload)))
            elif topic == "serial/rx":
                self._rx.append((timestamp_us, serial_line(payload)))
            elif topic == "hand/frame":
                self._frame_times.append(now)
            elif topic == "hand/raw":
                self._hand_times.append(now)
            elif topic == "tap":
                v.last_gesture = f"tap ({', '.join(map(str, payload.get('fingers', [])))})"

    def view(self) -> View:
        now = self._clock()
        with self._lock:
            v = copy.copy(self._v)
            v.latest = dict(self._v.latest)
            v.received_at = dict(self._v.received_at)
            v.counts = dict(self._v.counts)
            if self._tx or self._rx or not (self._calls_tx or self._calls_rx):
                v.tx, v.rx, v.traffic = list(self._tx), list(self._rx), "serial"
            else:
                v.tx, v.rx, v.traffic = list(self._calls_tx), list(self._calls_rx), "calls"
            times = self._frame_times if self._frame_times else self._hand_times
            recent = [t for t in times if now - t <= 1.0]
        v.hand_rate_hz = float(len(recent)) if recent else 0.0
        return v

    ARM_TOPICS = ("joints/state", "joints/command", "joints/ack", "target")

    def forget_arm(self) -> None:
        """Drop what the previous robot reported: after a switch the readouts wait for the new arm, and the
        assist means no fruit of the old scene (its mode and level are the operator's: they stay)."""
        with self._lock:
            for topic in self.ARM_TOPICS:
                self._v.latest.pop(topic, None)
                self._v.received_at.pop(topic, None)
            ts, assist = self._v.latest.get("assist", (0, None))
            if isinstance(assist, AssistState) and assist.phase != "idle":
                self._v.latest["assist"] = (ts, AssistState(assist.mode, assist.level, "idle"))
            self._v.version += 1
