"""A stand-in for Ultraleap's `leap` (leapc-python-bindings) with the same shape, for tests only.

It mirrors the public surface palmpick uses (leapc-python-api/src/leap: Connection with add_listener,
open(timeout=) as a context manager that starts a poll thread, set_tracking_mode; Listener.on_event
dispatching to on_connection_event / on_device_event / on_tracking_event; TrackingMode, HandType, EventType;
TrackingEvent with tracking_frame_id, timestamp, framerate, hands; Hand with palm and digits whose bones
have prev_joint/next_joint Vectors with x, y, z). The events come from STANDIN_FRAMES: Leap v6 JSON frames
set by the test (a real recording), played as fast as the listener takes them.
"""

from __future__ import annotations

import threading
from contextlib import contextmanager
from enum import Enum

STANDIN_FRAMES: list[dict] = []
STANDIN_STATE: dict = {}


class EventType(Enum):
    Connection = 2
    ConnectionLost = 3
    Device = 4
    Tracking = 0x100


class TrackingMode(Enum):
    Desktop = 0
    HMD = 1
    ScreenTop = 2


class HandType(Enum):
    Left = 0
    Right = 1


class LeapTimeoutError(Exception):
    pass


class Vector:
    def __init__(self, v):
        self._v = [float(c) for c in v]

    def __getitem__(self, i):
        return self._v[i]

    def __iter__(self):
        return iter(list(self._v))

    x = property(lambda self: self._v[0])
    y = property(lambda self: self._v[1])
    z = property(lambda self: self._v[2])


class _Obj:
    def __init__(self, **kw):
        self.__dict__.update(kw)


class Event:
    def __init__(self, type_, **kw):
        self.type = type_
        self.__dict__.update(kw)


def _hand(h: dict, pointables: list[dict]) -> _Obj:
    digits = []
    for k in range(5):
        p = next(p for p in pointables if p["handId"] == h["id"] and p["type"] == k)
        distal = _Obj(prev_joint=Vector(p["dipPosition"]), next_joint=Vector(p["tipPosition"]), width=8.0)
        digits.append(_Obj(finger_id=k, distal=distal, is_extended=p["extended"]))
    palm = _Obj(
        position=Vector(h["palmPosition"]),
        stabilized_position=Vector(h["stabilizedPalmPosition"]),
        velocity=Vector(h["palmVelocity"]),
        normal=Vector(h["palmNormal"]),
        direction=Vector(h["direction"]),
        width=80.0,
    )
    return _Obj(
        id=h["id"],
        type=HandType.Left if h["type"] == "left" else HandType.Right,
        confidence=h["confidence"],
        visible_time=1000,
        pinch_strength=h["pinchStrength"],
        grab_strength=h["grabStrength"],
        palm=palm,
        digits=digits,
    )


def tracking_event(frame: dict) -> Event:
    hands = [_hand(h, frame["pointables"]) for h in frame["hands"]]
    return Event(
        EventType.Tracking,
        tracking_frame_id=frame["id"],
        timestamp=frame["timestamp"],
        framerate=110.0,
        hands=hands,
    )


class Listener:
    def on_event(self, event):
        handler = {
            EventType.Connection: "on_connection_event",
            EventType.ConnectionLost: "on_connection_lost_event",
            EventType.Device: "on_device_event",
            EventType.Tracking: "on_tracking_event",
        }[event.type]
        getattr(self, handler)(event)

    def on_connection_event(self, event):
        pass

    def on_connection_lost_event(self, event):
        pass

    def on_device_event(self, event):
        pass

    def on_tracking_event(self, event):
        pass


class Connection:
    def __init__(self, *, listeners=None, poll_timeout=1, response_timeout=10):
        self._listeners = list(listeners or [])
        self._stop = threading.Event()
        self._thread = None

    def add_listener(self, listener):
        self._listeners.append(listener)

    def _emit(self, event):
        for listener in self._listeners:
            listener.on_event(event)

    def _poll_loop(self):
        self._emit(Event(EventType.Connection))
        self._emit(Event(EventType.Device, device=None))
        for frame in STANDIN_FRAMES:
            if self._stop.is_set():
                return
            self._emit(tracking_event(frame))
        STANDIN_STATE["played"] = True

    @contextmanager
    def open(self, *, auto_poll=True, timeout=10):
        if STANDIN_STATE.get("no_service"):
            raise LeapTimeoutError("Did not received expected event in time")
        STANDIN_STATE["opened"] = True
        self._thread = threading.Thread(target=self._poll_loop, daemon=True)
        self._thread.start()
        try:
            yield self
        finally:
            self._stop.set()
            self._thread.join()
            STANDIN_STATE["closed"] = True

    def set_tracking_mode(self, mode):
        STANDIN_STATE["tracking_mode"] = mode
