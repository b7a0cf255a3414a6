"""Spike rejection for the palm position.

Real recordings carry one- or two-frame spikes of 10-40 mm (grab.json frames 336-337, confidence2 and
test-paddle at low confidence, a 41 mm one at the end of jaanga leapmotion-03). A human palm cannot do that:
its acceleration stays below a few g, so within one frame it departs from a constant-velocity prediction by
0.5 a dt^2, under 1 mm at 110 fps. A sample further than `max_jump_mm` + 0.5 `max_accel` dt^2 from the
prediction is replaced by the prediction; if the departure persists for more than `max_hold` samples it is a
real displacement (the hand re-entered, tracking jumped back) and the stage accepts it and restarts there.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from palmpick.signal.base import check_sample


class SpikeRejector:
    def __init__(self, max_jump_mm: float = 8.0, max_accel_mm_s2: float = 30_000.0, max_hold: int = 3):
        if not (math.isfinite(max_jump_mm) and max_jump_mm > 0):
            raise ValueError(f"max_jump_mm must be > 0, got {max_jump_mm!r}")
        if not (math.isfinite(max_accel_mm_s2) and max_accel_mm_s2 >= 0):
            raise ValueError(f"max_accel_mm_s2 must be >= 0, got {max_accel_mm_s2!r}")
        if not isinstance(max_hold, int) or max_hold < 0:
            raise ValueError(f"max_hold must be an integer >= 0, got {max_hold!r}")
        self.max_jump_mm = max_jump_mm
        self.max_accel_mm_s2 = max_accel_mm_s2
        self.max_hold = max_hold
        self.rejected = 0  # count since construction, for reports
        self.reset()

    def reset(self) -> None:
        self._x: np.ndarray | None = None  # last accepted (or predicted) position
        self._v = np.zeros(3)  # smoothed velocity of accepted samples, mm/s
        self._last_t: int | None = None
        self._held = 0
        self.last_rejected = False

    def update(self, t_us: int, xyz: np.ndarray) -> np.ndarray:
        x = check_sample(t_us, xyz, self._last_t)
        if self._x is None or self._last_t is None:
            self._x, self._last_t, self.last_rejected = x, int(t_us), False
            return x.copy()
        dt = (int(t_us) - self._last_t) * 1e-6
        self._last_t = int(t_us)
        pred = self._x + self._v * dt
        allowed = self.max_jump_mm + 0.5 * self.max_accel_mm_s2 * dt * dt
        if float(np.linalg.norm(x - pred)) > allowed and self._held < self.max_hold:
            self._held += 1
            self.rejected += 1
            self.last_rejected = True
            self._x = pred
            return pred.copy()
        if self._held >= self.max_hold and float(np.linalg.norm(x - pred)) > allowed:
            # a lasting displacement: start again from here rather than drift toward it
            self._x, self._v, self._held, self.last_rejected = x, np.zeros(3), 0, False
            return x.copy()
        # velocity from accepted samples only, lightly smoothed (half-weight EMA) so noise does not steer it
        self._v = 0.5 * self._v + 0.5 * (x - self._x) / dt
        self._x, self._held, self.last_rejected = x, 0, False
        return x.copy()


class _Track:
    """One hand's palm for HandOutliers: the last accepted sample, the velocity before and after it."""

    __slots__ = ("t", "x", "v", "prev", "held")

    def __init__(self, t: int, x: np.ndarray, v: np.ndarray | None = None) -> None:
        self.t, self.x = t, x
        self.v = np.zeros(3) if v is None else v
        self.prev: tuple[int, np.ndarray, np.ndarray] | None = None  # (t, x, v) before x was accepted
        self.held = 0


class HandOutliers:
    """The tap detector's own outlier stage: per hand, its palm against a constant-velocity prediction; a
    rejected palm rejects the whole hand's frame (its fingertips' dips and its palm-speed sample alike), so one
    frame in which the tracker re-fits its hand model elsewhere cannot veto a tap or fake one.

    A departure of more than `max_jump_mm` + 0.5 `max_accel_mm_s2` dt^2 is rejected, for at most `max_hold`
    frames in a row (then it is a real displacement and the track restarts there). A jump that was small
    enough to pass (after a dropped frame the allowance grows with dt^2) would spoil the velocity and get the
    good frames after it rejected: when a frame misses the prediction but meets the one made before the last
    accepted frame, that last frame was the outlier; it is counted then and the track goes on from the good one.

    It sits outside the configurable [filter] stages (those steer the arm; the paper's chain has no spike
    stage), so the detector's input is cleaned whatever the chain. Every rejection is counted and dated:
    `rejected_frames` since construction and `per_s(t_us)` over the last second, for the hand panel and the
    session report.
    """

    def __init__(self, max_jump_mm: float = 8.0, max_accel_mm_s2: float = 10_000.0, max_hold: int = 3):
        SpikeRejector(max_jump_mm, max_accel_mm_s2, max_hold)  # validates the numbers
        self.max_jump_mm = max_jump_mm
        self.max_accel_mm_s2 = max_accel_mm_s2
        self.max_hold = max_hold
        # counts since construction (a reset restarts the tracks, not the session's tally)
        self.rejected_frames = 0  # hand frames whose palm was an outlier
        self.clipped_tips = 0  # single fingertip samples clipped by the detector (TapDetector._clip)
        self._dates: deque[int] = deque(maxlen=1024)
        self.retro = False  # set by accept(): the previous accepted frame of that hand was an outlier
        self.reset()

    def reset(self) -> None:
        self._tracks: dict[str, _Track] = {}

    def _allowed(self, dt_s: float) -> float:
        return self.max_jump_mm + 0.5 * self.max_accel_mm_s2 * dt_s * dt_s

    def _count(self, t_us: int) -> None:
        self.rejected_frames += 1
        self._dates.append(int(t_us))

    def accept(self, hand: str, t_us: int, palm: np.ndarray) -> bool:
        """True when this hand's frame is fit for the detector; False (counted) when its palm is an outlier."""
        t = int(t_us)
        x = np.asarray(palm, dtype=float)
        self.retro = False
        tr = self._tracks.get(hand)
        if tr is None:
            self._tracks[hand] = _Track(t, x)
            return True
        dt = (t - tr.t) * 1e-6
        if dt <= 0:
            return False  # the detector checks timestamps first; never here
        miss = float(np.linalg.norm(x - (tr.x + tr.v * dt)))
        if miss <= self._allowed(dt):
            new_v = 0.5 * tr.v + 0.5 * (x - tr.x) / dt  # lightly smoothed, as SpikeRejector
            tr.prev = (tr.t, tr.x, tr.v)
            tr.v, tr.x, tr.t, tr.held = new_v, x, t, 0
            return True
        if tr.held == 0 and tr.prev is not None:
            # the track as it was before the last accepted frame: does it explain this frame (as tightly as
            # one interval allows) much better than it explained that last frame?
            t0, x0, v0 = tr.prev
            miss0 = float(np.linalg.norm(x - (x0 + v0 * ((t - t0) * 1e-6))))
            last = float(np.linalg.norm(tr.x - (x0 + v0 * ((tr.t - t0) * 1e-6))))
            if miss0 <= self._allowed(dt) and last > miss0 + 0.5 * self.max_jump_mm:
                # the frame accepted last was the outlier (counted now, `retro` tells the detector)
                self._count(tr.t)
                self.retro = True
                self._tracks[hand] = _Track(t, x, v0)
                return True
        if tr.held >= self.max_hold:
            self._tracks[hand] = _Track(t, x)  # a lasting displacement: start again from here
            return True
        tr.held += 1
        self._count(t)
        return False

    def note_tip(self, t_us: int) -> None:
        self.clipped_tips += 1
        self._dates.append(int(t_us))

    def forget(self, hand: str) -> None:
        """The hand left view: its next frame starts a new track (no prediction from stale motion)."""
        self._tracks.pop(hand, None)

    def per_s(self, t_us: int, span_s: float = 1.0) -> float:
        """Rejections (hand frames and fingertip samples) per second over the last `span_s` up to t_us."""
        lo = int(t_us) - int(span_s * 1e6)
        while self._dates and self._dates[0] < lo:
            self._dates.popleft()
        return sum(1 for d in self._dates if d <= t_us) / span_s
