"""A hand for users with no Leap: its palm is a gizmo dragged in the page, a button makes it double tap.

It is a hand source like the Leap's (iterate for HandFrames at `rate_hz`), so the loop treats it exactly
as a tracked hand: the same filter, mapping, tap detector and safety. Positions are Leap millimetres
(+y up, +z toward the operator), clamped to the interaction box the Leap service reports for the paper's
device (docs/architecture.md, "Units and frames": centre (0, 200, 0), size 235.247 x 235.247 x 147.751 mm).

The double tap is finger motion, not a flag: the index tip dips toward the palm (along the palm normal,
which points down for a palm-down hand) by `TAP_DEPTH_MM` in `TAP_DOWN_S` and comes back in `TAP_UP_S`,
twice, lowest points `TAP_GAP_S` apart, slow enough to be sampled on a busy host (a 30 Hz source still
sees four frames of each dip). That is inside signal/taps.py's defaults (8-70 mm deep, >= 80 mm/s
down, back within 0.25 s, lowest points 0.08-0.40 s apart), so palmpick's own detector recognises it.
The depth is 30 mm: the detector judges the down speed between the dip's 20 % and 80 % levels, which a
30 mm dip in `TAP_DOWN_S` passes with a wide margin on a 30 Hz source, and it dates the tap's onset to the
finger's last still sample (signal/taps.py `motion_start`), so the double-tap duration the report prints
is the dip's own.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Iterator

from palmpick.errors import PalmpickError
from palmpick.hand.frame import Finger, Hand, HandFrame, InteractionBox

BOX = InteractionBox(center=(0.0, 200.0, 0.0), size=(235.247, 235.247, 147.751))
TAP_DEPTH_MM = 30.0
TAP_DOWN_S = 0.14
TAP_UP_S = 0.12
TAP_GAP_S = 0.32
MAX_BACKLOG_S = 0.5

# Fingertips relative to the palm centre of a flat right hand, palm down (Leap mm): thumb .. pinky.
_TIPS = ((-55.0, 5.0, -25.0), (-25.0, 0.0, -85.0), (0.0, 0.0, -92.0), (22.0, 0.0, -85.0), (42.0, 0.0, -65.0))


class DraggedHandError(PalmpickError, ValueError):
    pass


def _dip(t: float) -> float:
    """Depth (mm) of one tap t seconds after its onset: a smooth dip and return (half cosines)."""
    if t < 0 or t > TAP_DOWN_S + TAP_UP_S:
        return 0.0
    if t <= TAP_DOWN_S:
        return TAP_DEPTH_MM * 0.5 * (1 - math.cos(math.pi * t / TAP_DOWN_S))
    return TAP_DEPTH_MM * 0.5 * (1 + math.cos(math.pi * (t - TAP_DOWN_S) / TAP_UP_S))


class DraggedHand:
    """HandSource: a right hand at a position set by the page; `double_tap()` makes it tap twice."""

    name = "dragged"

    def __init__(
        self,
        rate_hz: float = 60.0,
        side: str = "right",
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if not 1.0 <= rate_hz <= 200.0:
            raise DraggedHandError(f"rate_hz must be in [1, 200], got {rate_hz}")
        if side not in ("left", "right"):
            raise DraggedHandError(f"side must be left or right, got {side!r}")
        self.rate_hz = rate_hz
        self.side = side
        self._clock, self._sleep = clock, sleep
        self._lock = threading.Lock()
        self._palm = BOX.center
        self._present = True
        self._tap_start: float | None = None
        self._closed = False
        self._t0 = clock()
        self._frame_id = 0

    # -- what the page sets ---------------------------------------------------------------------------
    def set_palm(self, palm_mm: tuple[float, float, float]) -> tuple[float, float, float]:
        """Move the palm (Leap mm), clamped to the interaction box; returns where it went. NaN refused."""
        if len(palm_mm) != 3 or not all(isinstance(v, int | float) and math.isfinite(v) for v in palm_mm):
            raise DraggedHandError(f"palm must be 3 finite numbers (mm), got {palm_mm!r}")
        clamped = tuple(
            min(max(float(v), c - s / 2), c + s / 2)
            for v, c, s in zip(palm_mm, BOX.center, BOX.size, strict=True)
        )
        with self._lock:
            self._palm = clamped  # type: ignore[assignment]
        return clamped  # type: ignore[return-value]

    @property
    def palm(self) -> tuple[float, float, float]:
        with self._lock:
            return self._palm

    def set_present(self, present: bool) -> None:
        """Take the hand away (the loop then sees no hand and holds) or bring it back."""
        with self._lock:
            self._present = bool(present)

    def double_tap(self) -> bool:
        """Start a double tap now; False if one is still under way."""
        now = self._clock()
        with self._lock:
            if self._tap_start is not None and now - self._tap_start < TAP_GAP_S + TAP_DOWN_S + TAP_UP_S:
                return False
            self._tap_start = now
        return True

    # -- what the loop reads ----------------------------------------------------------------------------
    def frame_at(self, t_s: float) -> HandFrame:
        with self._lock:
            palm, present, tap_start = self._palm, self._present, self._tap_start
        self._frame_id += 1
        ts_us = int(round((t_s - self._t0) * 1e6))
        if not present:
            return HandFrame(timestamp_us=ts_us, frame_id=self._frame_id, hands=(), interaction_box=BOX)
        dip = 0.0
        if tap_start is not None:
            dt = t_s - tap_start
            dip = _dip(dt) + _dip(dt - TAP_GAP_S)
        mirror = 1.0 if self.side == "right" else -1.0
        fingers = []
        for ftype, (dx, dy, dz) in enumerate(_TIPS):
            down = dip if ftype == 1 else 0.0  # the index finger taps
            fingers.append(
                Finger(
                    type=ftype,
                    id=10 + ftype,
                    tip_position=(palm[0] + mirror * dx, palm[1] + dy - down, palm[2] + dz),
                    tip_velocity=None,
                    direction=(0.0, 0.0, -1.0),
                    extended=True,
                )
            )
        hand = Hand(
            id=1,
            side=self.side,  # type: ignore[arg-type]
            confidence=1.0,
            palm_position=palm,
            palm_velocity=(0.0, 0.0, 0.0),
            palm_normal=(0.0, -1.0, 0.0),
            direction=(0.0, 0.0, -1.0),
            grab_strength=0.0,
            pinch_strength=0.0,
            fingers=tuple(fingers),
            stabilized_palm_position=palm,
        )
        return HandFrame(timestamp_us=ts_us, frame_id=self._frame_id, hands=(hand,), interaction_box=BOX)

    def __iter__(self) -> Iterator[HandFrame]:
        """Frames at the sensor's pace, each sampled at its own scheduled instant: a consumer that stalls
        gets the frames it missed (as a Leap service queues them), so a tap is never cut out of the
        stream; after a stall longer than MAX_BACKLOG_S the old frames are dropped instead."""
        period = 1.0 / self.rate_hz
        next_t = self._clock()
        while not self._closed:
            now = self._clock()
            if now < next_t:
                self._sleep(next_t - now)
                continue
            if now - next_t > MAX_BACKLOG_S:
                next_t = now
            t, next_t = next_t, next_t + period
            yield self.frame_at(t)

    def close(self) -> None:
        self._closed = True
