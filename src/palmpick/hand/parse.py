"""Leap WebSocket JSON frame -> HandFrame, with every check a frame must pass.

The Leap service's JSON frame (protocol v1..v6, see ../shared/data/leap/README.md) is the common format of
every source here: the WebSocket, recordings, and (after conversion) LeapC and the synthetic operator.
A frame that fails any check raises FrameError naming the field; callers drop it and count it
(FrameStats), so one bad frame never stops a stream.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from palmpick.errors import PalmpickError
from palmpick.hand.fingers import FingerTyper, infer_types
from palmpick.hand.frame import Finger, Hand, HandFrame, InteractionBox, Vec3

# Leap's tracking range reaches ~600 mm above the device (Leap service docs); a coordinate beyond this
# is not a hand but a corrupt number. Velocities: the real recordings spike to ~4600 mm/s when a hand
# enters (README), so only values beyond any hand's speed are absurd.
MAX_POSITION_MM = 1000.0
MAX_SPEED_MM_S = 20000.0
MAX_HANDS = 4  # the service reports at most two; more is corruption (leave room for a glitch frame)
MAX_POINTABLES = 40


class FrameError(PalmpickError, ValueError):
    """A frame that cannot be trusted. `reason` is a short code for counting, the message names the field."""

    def __init__(self, reason: str, field: str, message: str):
        self.reason = reason
        self.field = field
        super().__init__(f"{field}: {message}")


def _number(value: object, field: str, *, lo: float | None = None, hi: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise FrameError("bad_type", field, f"expected a number, got {type(value).__name__}")
    v = float(value)
    if not math.isfinite(v):
        raise FrameError("non_finite", field, f"not finite ({value!r})")
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise FrameError("out_of_range", field, f"{v!r} outside [{lo}, {hi}]")
    return v


def _integer(value: object, field: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise FrameError("bad_type", field, f"expected an integer, got {type(value).__name__}")
    if isinstance(value, float):
        if not math.isfinite(value) or value != int(value):
            raise FrameError("bad_type", field, f"expected an integer, got {value!r}")
    return int(value)


_NUM = (float, int)


def _vec3(value: object, field: str, limit: float) -> Vec3:
    # Fast path for the common, good case (a frame has ~40 vectors at 110 Hz); NaN fails every
    # comparison and inf the range, so anything unusual takes the checked path below and its message.
    if type(value) is list and len(value) == 3:
        x, y, z = value
        if (
            type(x) in _NUM
            and type(y) in _NUM
            and type(z) in _NUM
            and -limit <= x <= limit
            and -limit <= y <= limit
            and -limit <= z <= limit
        ):
            return (float(x), float(y), float(z))
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise FrameError("bad_type", field, f"expected 3 numbers, got {value!r:.60}")
    x, y, z = (_number(v, f"{field}[{i}]") for i, v in enumerate(value))
    if max(abs(x), abs(y), abs(z)) > limit:
        raise FrameError("absurd", field, f"({x:.6g}, {y:.6g}, {z:.6g}) beyond {limit:g}")
    return (x, y, z)


def _unit(value: object, field: str) -> Vec3:
    v = _vec3(value, field, 2.0)
    n = math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2)
    # The service sends unit vectors (|v| = 1 to 1e-5 in every stored file); anything far off is garbage.
    if not 0.5 <= n <= 1.5:
        raise FrameError("absurd", field, f"not a unit vector (norm {n:.3g})")
    return v


def _opt(obj: Mapping[str, Any], key: str, field: str, conv, *args, **kw):
    value = obj.get(key)
    return None if value is None else conv(value, f"{field}.{key}", *args, **kw)


def _parse_hand(raw: object, field: str) -> tuple[Hand, Mapping[str, Any]]:
    if not isinstance(raw, Mapping):
        raise FrameError("bad_type", field, "a hand must be an object")
    if "id" not in raw or "palmPosition" not in raw:
        raise FrameError("missing_field", field, "a hand needs id and palmPosition")
    side = raw.get("type")
    if side is not None and side not in ("left", "right"):
        raise FrameError("bad_type", f"{field}.type", f"expected left/right, got {side!r:.40}")
    hand = Hand(
        id=_integer(raw["id"], f"{field}.id"),
        side=side,
        confidence=_opt(raw, "confidence", field, _number, lo=0.0, hi=1.0),
        palm_position=_vec3(raw["palmPosition"], f"{field}.palmPosition", MAX_POSITION_MM),
        palm_velocity=_opt(raw, "palmVelocity", field, _vec3, MAX_SPEED_MM_S),
        palm_normal=_opt(raw, "palmNormal", field, _unit),
        direction=_opt(raw, "direction", field, _unit),
        grab_strength=_opt(raw, "grabStrength", field, _number, lo=0.0, hi=1.0),
        pinch_strength=_opt(raw, "pinchStrength", field, _number, lo=0.0, hi=1.0),
        stabilized_palm_position=_opt(raw, "stabilizedPalmPosition", field, _vec3, MAX_POSITION_MM),
    )
    return hand, raw


def _parse_pointable(raw: object, field: str) -> tuple[int, int | None, Finger] | None:
    """(hand id, type or None, Finger); None for a tool or a pointable that belongs to no hand."""
    if not isinstance(raw, Mapping):
        raise FrameError("bad_type", field, "a pointable must be an object")
    if "handId" not in raw or "tipPosition" not in raw or "id" not in raw:
        raise FrameError("missing_field", field, "a pointable needs id, handId and tipPosition")
    hand_id = _integer(raw["handId"], f"{field}.handId")
    tip = _vec3(raw["tipPosition"], f"{field}.tipPosition", MAX_POSITION_MM)
    if hand_id == -1 or raw.get("tool") is True:
        return None  # the service sends unattached pointables and tools with handId -1: no finger of ours
    ftype = raw.get("type")
    if ftype is not None:
        ftype = _integer(ftype, f"{field}.type")
        if not 0 <= ftype <= 4:
            raise FrameError("out_of_range", f"{field}.type", f"finger type {ftype} not in 0..4")
    extended = raw.get("extended")
    if extended is not None and not isinstance(extended, bool):
        raise FrameError("bad_type", f"{field}.extended", "expected true/false")
    finger = Finger(
        type=-1 if ftype is None else ftype,
        id=_integer(raw["id"], f"{field}.id"),
        tip_position=tip,
        tip_velocity=_opt(raw, "tipVelocity", field, _vec3, MAX_SPEED_MM_S),
        direction=_opt(raw, "direction", field, _unit),
        extended=extended,
    )
    return hand_id, ftype, finger


# The vector fields of keyTap/screenTap/circle/swipe gestures (../shared/data/leap/README.md)
_GESTURE_POINTS = ("position", "startPosition", "center")
_GESTURE_UNITS = ("direction", "normal")


def _check_gesture(g: Mapping[str, Any], field: str) -> None:
    """Old services' gestures are passed on as sent, but never with a NaN or a nonsense value in them."""
    if not isinstance(g.get("type"), str) or not isinstance(g.get("state", ""), str):
        raise FrameError("bad_type", f"{field}.type", "a gesture needs a type (and state) string")
    for key in _GESTURE_POINTS:
        if key in g:
            _vec3(g[key], f"{field}.{key}", MAX_POSITION_MM)
    for key in _GESTURE_UNITS:
        if key in g:
            _vec3(g[key], f"{field}.{key}", 2.0)
    for key in ("duration", "progress", "radius", "speed"):
        if key in g:
            _number(g[key], f"{field}.{key}")


def parse_frame(obj: object, typer: FingerTyper | None = None) -> HandFrame:
    """Check and convert one Leap JSON frame. Raises FrameError; never returns a half-valid frame.

    Fingers without a `type` (protocol v1) get one inferred from the hand's geometry
    (palmpick.hand.fingers); pass a FingerTyper to keep those types stable across a stream.
    """
    if not isinstance(obj, Mapping):
        raise FrameError("not_object", "frame", f"expected a JSON object, got {type(obj).__name__}")
    for key in ("id", "timestamp"):
        if key not in obj:
            raise FrameError("missing_field", key, "a frame needs id and timestamp")
    frame_id = _integer(obj["id"], "id")
    timestamp = _integer(obj["timestamp"], "timestamp")
    if timestamp < 0:
        raise FrameError("out_of_range", "timestamp", f"negative ({timestamp})")
    raw_hands = obj.get("hands", [])
    raw_pointables = obj.get("pointables", [])
    if not isinstance(raw_hands, list) or len(raw_hands) > MAX_HANDS:
        raise FrameError("bad_type", "hands", f"expected a list of at most {MAX_HANDS} hands")
    if not isinstance(raw_pointables, list) or len(raw_pointables) > MAX_POINTABLES:
        raise FrameError("bad_type", "pointables", f"expected a list of at most {MAX_POINTABLES}")
    hands = [_parse_hand(h, f"hands[{i}]")[0] for i, h in enumerate(raw_hands)]
    ids = [h.id for h in hands]
    if len(set(ids)) != len(ids):
        raise FrameError("duplicate", "hands", f"two hands share an id ({ids})")

    by_hand: dict[int, list[Finger]] = {h.id: [] for h in hands}
    typed: dict[int, bool] = {h.id: True for h in hands}
    for i, p in enumerate(raw_pointables):
        parsed = _parse_pointable(p, f"pointables[{i}]")
        if parsed is None:
            continue
        hand_id, ftype, finger = parsed
        if hand_id not in by_hand:
            continue  # a pointable of a hand not in this frame (seen in v1 data): not ours to use
        by_hand[hand_id].append(finger)
        typed[hand_id] &= ftype is not None

    out: list[Hand] = []
    for hand in hands:
        fingers = by_hand[hand.id]
        if fingers and not typed[hand.id]:
            fingers = typer.assign(hand, fingers) if typer is not None else infer_types(hand, fingers)
        fingers.sort(key=lambda f: (f.type < 0, f.type, f.id))
        seen = [f.type for f in fingers if f.type >= 0]
        if len(set(seen)) != len(seen):
            raise FrameError("duplicate", f"hand {hand.id} pointables", f"two fingers of one type ({seen})")
        out.append(_with_fingers(hand, tuple(fingers)))

    if typer is not None:
        typer.retain(set(ids))
    box = None
    raw_box = obj.get("interactionBox")
    if raw_box is not None:
        if not isinstance(raw_box, Mapping) or "center" not in raw_box or "size" not in raw_box:
            raise FrameError("bad_type", "interactionBox", "expected {center, size}")
        size = _vec3(raw_box["size"], "interactionBox.size", MAX_POSITION_MM)
        if min(size) <= 0:
            raise FrameError("out_of_range", "interactionBox.size", f"not positive {size}")
        box = InteractionBox(
            center=_vec3(raw_box["center"], "interactionBox.center", MAX_POSITION_MM), size=size
        )

    gestures = obj.get("gestures", [])
    if not isinstance(gestures, list) or not all(isinstance(g, Mapping) for g in gestures):
        raise FrameError("bad_type", "gestures", "expected a list of objects")
    for i, g in enumerate(gestures):
        _check_gesture(g, f"gestures[{i}]")
    return HandFrame(
        timestamp_us=timestamp,
        frame_id=frame_id,
        hands=tuple(out),
        interaction_box=box,
        gestures=tuple(dict(g) for g in gestures),
    )


def _with_fingers(hand: Hand, fingers: tuple[Finger, ...]) -> Hand:
    from dataclasses import replace

    return replace(hand, fingers=fingers)
