"""The robot station's pick trigger: the operator detected the double tap; the robot only acts on it.

The control loop (control/loop.py) asks its trigger `update(frame) -> (taps, pick)` on each tracked frame.
On the robot station that trigger is this queue of picks that came over the network (already checked:
lease, sequence, age), released on the first frame at or after the pick's own timestamp, so the loop's
safety checks (pick_refusal, path_refusal) still decide whether the pick runs.
"""

from __future__ import annotations

from collections import deque
from typing import Any

from palmpick.hand.frame import HandFrame
from palmpick.remote.messages import MessageError
from palmpick.signal.trigger import Pick


def pick_from_event(body: dict[str, Any]) -> Pick:
    try:
        t, onset = int(body["timestamp"]), int(body["onset_us"])
        fingers = tuple(str(f) for f in body.get("fingers", ()))
        return Pick(
            t,
            str(body.get("gesture", "double_tap")),
            str(body.get("hand", "")),
            fingers,
            onset,
            int(body.get("latency_us", 0)),
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise MessageError(f"pick event: {exc}") from exc


def pick_event(pick: Pick) -> dict[str, Any]:
    return pick.as_event() | {"onset_us": pick.onset_us, "latency_us": pick.latency_us}


class RemoteTrigger:
    def __init__(self, max_pending: int = 4) -> None:
        self._pending: deque[Pick] = deque(maxlen=max_pending)

    def push(self, pick: Pick) -> None:
        self._pending.append(pick)

    def reset(self) -> None:
        self._pending.clear()  # the loop resets its trigger when tracking (re)starts: old requests lapse

    def tracker_stats(self) -> dict[str, Any]:
        """None here: the operator's station runs the tap detector and its outlier stage, so the tracker's
        frame rate and rejected frames are its figures (the operator's summary); the robot sees only picks."""
        return {}

    def update(self, frame: HandFrame) -> tuple[list, Pick | None]:
        if self._pending and frame.timestamp_us >= self._pending[0].timestamp_us:
            return [], self._pending.popleft()
        return [], None
