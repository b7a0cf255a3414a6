"""The LeapC source: HandFrames from Ultraleap's `leap` Python bindings (Gemini service >= 5.17).

The bindings (github.com/ultraleap/leapc-python-bindings) are built against Ultraleap's SDK and are not
on PyPI, where an unrelated package is also called `leap`. So this source checks what it imports: the
module must have `leap.Connection` and `leap.Listener`; otherwise DeviceNotFound names what to install.
Never a silent fallback to another hand source.

Each tracking event (`tracking_frame_id`, `timestamp` us, `framerate`, `hands`: `id`, `type`,
`confidence`, `pinch_strength`, `grab_strength`, `palm` {position, stabilized_position, velocity, normal,
direction}, `digits` [thumb..pinky] with bones, the tip being `digits[i].distal.next_joint`) becomes the
Leap v6 JSON frame it corresponds to and passes the same FrameIntake as every other source, so LeapC
data gets the same checks and can be recorded as JSONL (`palmpick record --hand leapc`). LeapC reports
no interaction box and no fingertip velocity: those stay None. LeapC's tracking space is the Leap's:
millimetres, right-handed, +y up, origin at the device.
"""

from __future__ import annotations

import contextlib
import importlib
import json
import logging
import math
import queue
import threading
from collections.abc import Callable, Iterator
from types import ModuleType
from typing import Any

from palmpick.errors import DeviceNotFound
from palmpick.hand.frame import HandFrame
from palmpick.hand.intake import FrameIntake, FrameStats

log = logging.getLogger(__name__)

INSTALL_HINT = (
    "install Ultraleap's LeapC Python bindings (github.com/ultraleap/leapc-python-bindings, built against "
    "the Ultraleap Gemini SDK; `pip install leap` from PyPI is an unrelated package)"
)


def import_leap(name: str = "leap") -> ModuleType:
    """The LeapC bindings module, or DeviceNotFound saying what is missing."""
    try:
        mod = importlib.import_module(name)
    except ImportError as exc:
        raise DeviceNotFound(f"LeapC bindings not importable ({exc}): {INSTALL_HINT}") from exc
    except Exception as exc:  # noqa: BLE001 - the real bindings raise a bare Exception when the SDK is missing
        raise DeviceNotFound(
            f"LeapC bindings failed to load ({exc}): is the Ultraleap SDK installed?"
        ) from exc
    missing = [a for a in ("Connection", "Listener") if not hasattr(mod, a)]
    if missing:
        where = getattr(mod, "__file__", "?")
        raise DeviceNotFound(
            f"the importable `{name}` ({where}) is not Ultraleap's bindings (no leap.{', leap.'.join(missing)}): "
            f"{INSTALL_HINT}"
        )
    return mod


# a struct, event or listener of Ultraleap's `leap` bindings (leapc-python-api), which ship no types
LeapValue = Any


def _vec(v: LeapValue) -> list[float]:
    try:
        return [float(v.x), float(v.y), float(v.z)]
    except AttributeError:
        return [float(c) for c in v]


def _side(hand_type: LeapValue) -> str | None:
    text = str(getattr(hand_type, "name", hand_type)).lower()
    if text.endswith("left"):
        return "left"
    if text.endswith("right"):
        return "right"
    return None


def _unit(a: list[float], b: list[float]) -> list[float] | None:
    d = [b[i] - a[i] for i in range(3)]
    n = math.sqrt(sum(c * c for c in d))
    return [c / n for c in d] if n > 1e-9 else None


def tracking_event_to_leap_json(event: LeapValue) -> dict[str, Any]:
    """One LeapC tracking event as a Leap v6 WebSocket frame (see the module text)."""
    hands, pointables = [], []
    for hand in event.hands:
        palm = hand.palm
        hd: dict[str, Any] = {
            "id": int(hand.id),
            "type": _side(hand.type),
            "confidence": float(hand.confidence),
            "palmPosition": _vec(palm.position),
            "stabilizedPalmPosition": _vec(palm.stabilized_position),
            "palmVelocity": _vec(palm.velocity),
            "palmNormal": _vec(palm.normal),
            "direction": _vec(palm.direction),
            "grabStrength": float(hand.grab_strength),
            "pinchStrength": float(hand.pinch_strength),
        }
        hands.append({k: v for k, v in hd.items() if v is not None})
        for k, digit in enumerate(hand.digits):  # thumb, index, middle, ring, pinky
            distal = digit.distal
            tip, base = _vec(distal.next_joint), _vec(distal.prev_joint)
            pd: dict[str, Any] = {
                "id": int(hand.id) * 10 + k,  # the v6 convention of every recording in ../shared
                "handId": int(hand.id),
                "type": k,
                "tipPosition": tip,
                "extended": bool(digit.is_extended),
            }
            direction = _unit(base, tip)
            if direction is not None:
                pd["direction"] = direction
            pointables.append(pd)
    return {
        "id": int(event.tracking_frame_id),
        "timestamp": int(event.timestamp),
        "currentFrameRate": float(event.framerate),
        "hands": hands,
        "pointables": pointables,
        "gestures": [],
    }


class LeapCSource:
    name = "leapc"

    def __init__(
        self,
        tracking_mode: str = "Desktop",
        on_event: Callable[[dict[str, Any]], None] | None = None,
        on_message: Callable[[str], None] | None = None,
        module: str = "leap",
        open_timeout_s: float = 10.0,
    ) -> None:
        self.leap = import_leap(module)
        if not hasattr(self.leap.TrackingMode, tracking_mode):
            raise ValueError("tracking_mode must be a leap.TrackingMode name (Desktop, HMD, ScreenTop)")
        self.tracking_mode = tracking_mode
        self.on_event = on_event
        self.on_message = on_message
        self.open_timeout_s = open_timeout_s
        self.stats = FrameStats()
        self.intake = FrameIntake(self.stats, source="leapc")
        self.overruns = 0
        self._closed = threading.Event()
        self._queue: queue.Queue = queue.Queue(maxsize=256)

    def _report(self, event: dict[str, Any]) -> None:
        log.info("leapc: %s", event)
        if self.on_event is not None:
            self.on_event(event)

    def _on_tracking(self, event: LeapValue) -> None:
        try:
            msg = tracking_event_to_leap_json(event)
        except Exception as exc:  # noqa: BLE001 - a malformed event is a dropped frame, not a dead thread
            self.intake.drop("bad_event", f"leapc tracking event: {exc}")
            return
        if self.on_message is not None:
            self.on_message(json.dumps(msg))
        frame = self.intake.accept(msg)
        if frame is None:
            return
        while True:  # newest wins: a slow consumer loses the oldest frame
            try:
                self._queue.put_nowait(frame)
                return
            except queue.Full:
                with contextlib.suppress(queue.Empty):
                    self._queue.get_nowait()
                    self.overruns += 1

    def _listener(self) -> LeapValue:
        source = self

        class _Listener(self.leap.Listener):  # type: ignore[name-defined]
            def on_connection_event(self, event: LeapValue) -> None:
                source._report({"type": "connected", "via": "leapc"})

            def on_connection_lost_event(self, event: LeapValue) -> None:
                source._report({"type": "disconnected", "via": "leapc"})

            def on_device_event(self, event: LeapValue) -> None:
                serial = None
                with contextlib.suppress(Exception):
                    serial = event.device.get_info().serial
                source._report({"type": "deviceEvent", "state": {"attached": True, "serial": serial}})

            def on_device_lost_event(self, event: LeapValue) -> None:
                source._report({"type": "deviceEvent", "state": {"attached": False}})

            def on_tracking_event(self, event: LeapValue) -> None:
                source._on_tracking(event)

        return _Listener()

    def __iter__(self) -> Iterator[HandFrame]:
        if self.on_message is not None:
            self.on_message(json.dumps({"version": 6, "serviceVersion": "leapc"}))
        conn = self.leap.Connection()
        conn.add_listener(self._listener())
        try:
            ctx = conn.open(timeout=self.open_timeout_s)
            ctx.__enter__()
        except Exception as exc:  # noqa: BLE001 - LeapTimeoutError and friends
            raise DeviceNotFound(f"LeapC: no Ultraleap tracking service answered ({exc!r})") from exc
        try:
            conn.set_tracking_mode(getattr(self.leap.TrackingMode, self.tracking_mode))
            while not self._closed.is_set():
                try:
                    yield self._queue.get(timeout=0.2)
                except queue.Empty:
                    continue
        finally:
            ctx.__exit__(None, None, None)

    def close(self) -> None:
        self._closed.set()
