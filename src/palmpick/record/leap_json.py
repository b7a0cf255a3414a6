"""Raw hand frames in a session: each HandFrame as the Leap v6 JSON frame it came from (or would have
come as), on the topic "hand/frame". A recorded session then replays through the same parser
(palmpick.hand.parse.parse_frame) and pipeline as any Leap recording (`palmpick replay SESSION.mcap`).

Fields follow the Leap WebSocket protocol v6 (../shared/data/leap/README.md): hands[] with id, type
(left/right), confidence, palmPosition, palmVelocity, palmNormal, direction, grabStrength, pinchStrength,
stabilizedPalmPosition; pointables[] with id, handId, type (0 thumb .. 4 pinky), tipPosition,
tipVelocity, direction, extended; interactionBox {center, size}.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from palmpick.hand.frame import HandFrame

log = logging.getLogger(__name__)

FRAME_TOPIC = "hand/frame"
Sink = Callable[[str, int, dict[str, Any]], None]


def _put(d: dict[str, Any], key: str, value: object) -> None:
    if value is not None:
        d[key] = list(value) if isinstance(value, tuple) else value


def frame_to_leap_json(frame: HandFrame) -> dict[str, Any]:
    hands, pointables = [], []
    for h in frame.hands:
        hd: dict[str, Any] = {"id": h.id, "palmPosition": list(h.palm_position)}
        _put(hd, "type", h.side)
        _put(hd, "confidence", h.confidence)
        _put(hd, "palmVelocity", h.palm_velocity)
        _put(hd, "palmNormal", h.palm_normal)
        _put(hd, "direction", h.direction)
        _put(hd, "grabStrength", h.grab_strength)
        _put(hd, "pinchStrength", h.pinch_strength)
        _put(hd, "stabilizedPalmPosition", h.stabilized_palm_position)
        hands.append(hd)
        for f in h.fingers:
            pd: dict[str, Any] = {"id": f.id, "handId": h.id, "tipPosition": list(f.tip_position)}
            if f.type >= 0:
                pd["type"] = f.type
            _put(pd, "tipVelocity", f.tip_velocity)
            _put(pd, "direction", f.direction)
            _put(pd, "extended", f.extended)
            pointables.append(pd)
    out: dict[str, Any] = {
        "id": frame.frame_id,
        "timestamp": frame.timestamp_us,
        "hands": hands,
        "pointables": pointables,
    }
    if frame.interaction_box is not None:
        out["interactionBox"] = {
            "center": list(frame.interaction_box.center),
            "size": list(frame.interaction_box.size),
        }
    if frame.gestures:
        out["gestures"] = [dict(g) for g in frame.gestures]
    return out


class RecordedSource:
    """Wraps a hand source: every frame it yields is also sent to `sink` (a SessionRecorder) as
    "hand/frame", before the loop sees it, so a session holds the raw input even of frames the loop drops."""

    def __init__(self, source: Iterable[HandFrame], sink: Sink) -> None:
        self.source = source
        self.sink = sink
        self.name = getattr(source, "name", type(source).__name__)

    def __iter__(self) -> Iterator[HandFrame]:
        for frame in self.source:
            self.sink(FRAME_TOPIC, frame.timestamp_us, frame_to_leap_json(frame))
            yield frame

    def __getattr__(self, name: str) -> Any:  # stats, close, set_palm... of the wrapped source
        return getattr(self.source, name)


def leap_messages_from_session(events: Iterable[Any]) -> Iterator[dict[str, Any]]:
    """The Leap JSON frames of a session's events: its "hand/frame" messages; a session recorded
    without them (a loop publishing only hand/raw) gives palm-only frames, and says so."""
    events = list(events)
    frames = [e for e in events if e.topic == FRAME_TOPIC]
    if frames:
        yield {"version": 6}
        for e in frames:
            yield e.payload
        return
    raw = [e for e in events if e.topic == "hand/raw"]
    if not raw:
        return
    log.warning(
        "session has no raw frames (%s): replaying the steering palm only, without fingers", FRAME_TOPIC
    )
    yield {"version": 6}
    for n, e in enumerate(raw):
        p = e.payload
        hand: dict[str, Any] = {"id": 1, "palmPosition": p.get("palm")}
        if p.get("side") in ("left", "right"):
            hand["type"] = p["side"]
        if isinstance(p.get("confidence"), int | float):
            hand["confidence"] = p["confidence"]
        yield {"id": n + 1, "timestamp": e.timestamp_us, "hands": [hand], "pointables": []}
