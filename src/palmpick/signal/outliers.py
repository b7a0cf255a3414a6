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


class HandOutliers:
    """The tap detector's own outlier stage: per hand, its palm through a SpikeRejector; a rejected palm
    rejects the whole hand's frame (its fingertips' dips and its palm-speed sample alike), so one frame in
    which the tracker re-fits its hand model elsewhere cannot veto a tap or fake one.

    It sits outside the configurable [filter] stages (those steer the arm; the paper's chain has no spike
    stage), so the detector's input is cleaned whatever the chain. Every rejection is counted and dated:
    `rejected_frames` since the start and `per_s(t_us)` over the last second, for the hand panel and the
    session report.
    """

    def __init__(self, max_jump_mm: float = 8.0, max_accel_mm_s2: float = 10_000.0, max_hold: int = 3):
        self.max_jump_mm = max_jump_mm
        self.max_accel_mm_s2 = max_accel_mm_s2
        self.max_hold = max_hold
        SpikeRejector(max_jump_mm, max_accel_mm_s2, max_hold)  # validates the numbers
        # counts since construction (a reset restarts the tracks, not the session's tally)
        self.rejected_frames = 0  # hand frames whose palm was an outlier
        self.clipped_tips = 0  # single fingertip samples clipped by the detector (TapDetector._clip)
        self._dates: deque[int] = deque(maxlen=1024)
        self.reset()

    def reset(self) -> None:
        self._palms: dict[str, SpikeRejector] = {}

    def accept(self, hand: str, t_us: int, palm: np.ndarray) -> bool:
        """True when this hand's frame is fit for the detector; False (counted) when its palm is an outlier."""
        rej = self._palms.get(hand)
        if rej is None:
            rej = self._palms[hand] = SpikeRejector(self.max_jump_mm, self.max_accel_mm_s2, self.max_hold)
        rej.update(t_us, palm)
        if rej.last_rejected:
            self.rejected_frames += 1
            self._dates.append(int(t_us))
            return False
        return True

    def note_tip(self, t_us: int) -> None:
        self.clipped_tips += 1
        self._dates.append(int(t_us))

    def forget(self, hand: str) -> None:
        """The hand left view: its next frame starts a new track (no prediction from stale motion)."""
        self._palms.pop(hand, None)

    def per_s(self, t_us: int, span_s: float = 1.0) -> float:
        """Rejections (hand frames and fingertip samples) per second over the last `span_s` up to t_us."""
        lo = int(t_us) - int(span_s * 1e6)
        while self._dates and self._dates[0] < lo:
            self._dates.popleft()
        return sum(1 for d in self._dates if d <= t_us) / span_s
