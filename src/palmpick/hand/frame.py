"""HandFrame: the one stream every hand source produces.

Units are Leap millimetres (right-handed, origin at the device's top centre, +y up, +z toward the
operator), velocities in mm/s, timestamps in device microseconds (never rebased).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

Vec3 = tuple[float, float, float]
FINGER_NAMES = ("thumb", "index", "middle", "ring", "pinky")


@dataclass(frozen=True, slots=True)
class Finger:
    type: int  # 0 thumb .. 4 pinky; protocol v1 has no type: the source infers it (-1 if it cannot)
    id: int  # the device's pointable id (unstable in protocol v1)
    tip_position: Vec3
    tip_velocity: Vec3 | None
    direction: Vec3 | None
    extended: bool | None


@dataclass(frozen=True, slots=True)
class Hand:
    id: int
    side: Literal["left", "right"] | None  # None in protocol v1 data
    confidence: float | None
    palm_position: Vec3
    palm_velocity: Vec3 | None
    palm_normal: Vec3 | None
    direction: Vec3 | None
    grab_strength: float | None
    pinch_strength: float | None
    fingers: tuple[Finger, ...] = ()
    stabilized_palm_position: Vec3 | None = None


@dataclass(frozen=True, slots=True)
class InteractionBox:
    center: Vec3
    size: Vec3  # width (x), height (y), depth (z)


@dataclass(frozen=True, slots=True)
class HandFrame:
    timestamp_us: int
    frame_id: int
    hands: tuple[Hand, ...] = ()
    interaction_box: InteractionBox | None = None
    gestures: tuple[dict, ...] = field(default=())  # device gestures as sent (old services only)

    def hand(self, side: Literal["left", "right"]) -> Hand | None:
        for h in self.hands:
            if h.side == side:
                return h
        return None
