"""Spike rejection for the palm position: the filter chain's stage (SpikeRejector) and the tap detector's
own (HandOutliers).

Real recordings carry one- or two-frame spikes of 10-40 mm (grab.json frames 336-337, confidence2 and
test-paddle at low confidence, a 41 mm one at the end of jaanga leapmotion-03). A human palm cannot do that:
its acceleration stays below about 1 g (a reach's peak is ~5.8 A / T^2, 5.4 m/s^2 for 150 mm in 0.4 s), so
within one frame it departs from a constant-velocity prediction by 0.5 a dt^2, under 1 mm at 60 fps. A sample
further than `max_jump_mm` + 0.5 `max_accel_mm_s2` dt^2 from the prediction is held back and the prediction
given out instead; the samples after it decide (the look-back):

- the next sample meets the prediction again: the held ones were a spike of one or two frames, removed;
- the departure persists for more than `max_hold` samples: it is a real displacement (the hand re-entered,
  tracking jumped back) and the stage accepts it and restarts there, `max_hold` frames late;
- a sample misses the prediction but meets the one made before the last accepted sample: that last sample
  was a spike small enough to pass (after a dropped frame the allowance grows with dt^2). It has gone out
  already; it is counted then, and the track forgets it, so its velocity cannot carry the predictions (and
  the held output) away from the good samples after it.

8 mm is five times the ~1.6 mm per-axis spread of a sample about its prediction at the paper's noise
(Table 3's widths halved: 1 mm of sensor noise, and the prediction's own from the last two samples), so a
still or reaching palm is held back about once in 10^4 frames, and then only by a frame.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from palmpick.signal.base import check_sample

# The prediction's velocity is an EMA of the accepted samples' steps with this time constant, whatever the
# frame rate: at 200 fps one step of 1 mm noise reads as 200 mm/s, and a per-sample half-weight EMA let one
# noisy sample carry the held output 5 mm away; over 20 ms the noise averages out, while a reach's velocity
# (at most ~5.4 m/s^2 of acceleration) is trailed by ~0.1 m/s, 2-4 mm over a 16-38 ms frame interval, well
# inside the allowance.
VELOCITY_TAU_S = 0.02


class SpikeRejector:
    def __init__(self, max_jump_mm: float = 8.0, max_accel_mm_s2: float = 10_000.0, max_hold: int = 2):
        if not (math.isfinite(max_jump_mm) and max_jump_mm > 0):
            raise ValueError(f"max_jump_mm must be > 0, got {max_jump_mm!r}")
        if not (math.isfinite(max_accel_mm_s2) and max_accel_mm_s2 >= 0):
            raise ValueError(f"max_accel_mm_s2 must be >= 0, got {max_accel_mm_s2!r}")
        if not isinstance(max_hold, int) or max_hold < 0:
            raise ValueError(f"max_hold must be an integer >= 0, got {max_hold!r}")
        self.max_jump_mm = max_jump_mm
        self.max_accel_mm_s2 = max_accel_mm_s2
        self.max_hold = max_hold
        self.rejected = 0  # samples held back or found to be spikes, since construction, for reports
        self.passed_spikes = 0  # of those, spikes that had gone out before the next sample showed them
        self.reset()

    def reset(self) -> None:
        self._tr: _Track | None = None
        self._last_t: int | None = None
        self.last_rejected = False

    def _allowed(self, dt_s: float) -> float:
        return self.max_jump_mm + 0.5 * self.max_accel_mm_s2 * dt_s * dt_s

    def _weight(self, dt_s: float) -> float:
        return 1.0 - math.exp(-dt_s / VELOCITY_TAU_S)

    def update(self, t_us: int, xyz: np.ndarray) -> np.ndarray:
        x = check_sample(t_us, xyz, self._last_t)
        t = int(t_us)
        self._last_t = t
        tr = self._tr
        if tr is None:
            self._tr, self.last_rejected = _Track(t, x), False
            return x.copy()
        dt = (t - tr.t) * 1e-6  # since the last accepted sample: the allowance grows over held ones
        pred = tr.x + tr.v * dt
        if float(np.linalg.norm(x - pred)) <= self._allowed(dt):
            tr.advance(t, x, self._weight(dt))  # any held samples were a spike: they never went out
            self.last_rejected = False
            return x.copy()
        if tr.held == 0 and tr.prev is not None:
            t0, x0, v0 = tr.prev
            miss0 = float(np.linalg.norm(x - (x0 + v0 * ((t - t0) * 1e-6))))
            last = float(np.linalg.norm(tr.x - (x0 + v0 * ((tr.t - t0) * 1e-6))))
            if miss0 <= self._allowed((t - t0) * 1e-6) and last > miss0 + 0.5 * self.max_jump_mm:
                # the sample accepted last was the spike: go on from the track as it was before it
                self.rejected += 1
                self.passed_spikes += 1
                self._tr = _Track(t0, x0, v0)
                self._tr.advance(t, x, self._weight((t - t0) * 1e-6))
                self.last_rejected = False
                return x.copy()
        if tr.held >= self.max_hold:
            # a lasting displacement: start again from here rather than drift toward it
            self._tr, self.last_rejected = _Track(t, x), False
            return x.copy()
        tr.held += 1
        self.rejected += 1
        self.last_rejected = True
        return pred


class _Track:
    """One palm track: the last accepted sample, the velocity before and after it, the samples held since."""

    __slots__ = ("t", "x", "v", "prev", "held")

    def __init__(self, t: int, x: np.ndarray, v: np.ndarray | None = None) -> None:
        self.t, self.x = t, x
        self.v = np.zeros(3) if v is None else v
        self.prev: tuple[int, np.ndarray, np.ndarray] | None = None  # (t, x, v) before x was accepted
        self.held = 0

    def advance(self, t: int, x: np.ndarray, weight: float = 0.5) -> None:
        """Accept sample x at t: the velocity from accepted samples only, smoothed (an EMA giving the newest
        step `weight`) so that noise does not steer the prediction."""
        new_v = (1.0 - weight) * self.v + weight * (x - self.x) / ((t - self.t) * 1e-6)
        self.prev = (self.t, self.x, self.v)
        self.v, self.x, self.t, self.held = new_v, x, t, 0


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
            tr.advance(t, x)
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
