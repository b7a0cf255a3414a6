"""The operator model's ranges for the trigger evaluation, from human data: one place, apart from the detector.

Nothing here is read from the detector's config (signal/taps.TapConfig): an evaluation that generates taps
inside the detector's own limits can only confirm them. Each range says where it comes from:

- the double tap's duration, from the paper's Table 4 ("response time of double-click command", 20 fruits:
  mean 332 ms, 312-367 ms; seed/000_ffe7494a0829afdb.txt). It is taken as the human part of the gesture, from
  the first tap's onset to the finger back at rest after the second tap;
- a tap's depth in air, its stroke times (down vs up) and how far the other fingers follow, measured on the
  two real taps of ../shared/data/leap/leapjs-plugins finger-tap-54fps (the spliced real double tap is made of
  the same two taps): `measure_real_taps` does the measuring and tests/test_signal_operator_ranges.py checks
  these numbers against it;
- the palm's slow drift during the taps, from the same recording (palm speed over 60 ms spans);
- the fingers: index and middle (the paper's Fig. 13 double tap is made with one finger; the recording's is
  the middle);
- the pause between the first tap's return and the second's descent: the recording holds no double tap, so
  this one is a modelling choice, 0-40 ms, and is labelled so;
- the gaps at which the real double tap is spliced (signal/splice.py): its two lowest points lie inside the
  gesture, so no further apart than Table 4's longest double tap, 367 ms; 0.2, 0.3 and 0.367 s. (A 0.4 s
  splice is a slower gesture than any of the paper's 20: not a double tap by the human data.)
- Leap's own KeyTap defaults (../shared/reference/leap-and-filters.md: 50 mm/s min down speed, 3 mm min
  distance over 0.1 s) bound what the old service called a tap: every tap here is far above them.

The tracker's artifacts (benchmarks/tracker_artifacts.py) take their sizes from the recordings too: grab.json
jumps 24-27 mm in one frame, test-paddle-rightwards 27 mm; finger-tap-54fps drops 3 of 88 frame intervals
(27-36 ms instead of 18).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from palmpick.hand.frame import HandFrame

# Table 4, "response time of double-click command" (ms), fruits 1-20
TABLE4_DOUBLE_TAP_MS = (
    347, 312, 319, 355, 322, 326, 319, 340, 338, 342, 348, 367, 314, 328, 325, 314, 325, 316, 349, 337,
)  # fmt: skip


@dataclass(frozen=True)
class OperatorRanges:
    double_tap_ms: tuple[float, float] = (312.0, 367.0)  # Table 4's range (mean 332)
    depth_mm: tuple[float, float] = (34.5, 41.8)  # the middle finger's two real taps
    up_over_down: tuple[float, float] = (0.88, 1.18)  # the real taps' up time / down time (190/217, 235/199)
    neighbour_follow: tuple[float, float] = (0.60, 0.89)  # ring and pinky follow the middle by 60-89 %
    far_follow: tuple[float, float] = (0.03, 0.20)  # thumb and index hardly move (3-20 %)
    palm_drift_mm_s: tuple[float, float] = (0.0, 45.0)  # 90th percentile of the palm's 60 ms speed: 45 mm/s
    pause_ms: tuple[float, float] = (0.0, 40.0)  # a modelling choice (no recorded double tap)
    fingers: tuple[str, ...] = ("index", "middle")
    palm_noise_mm: float = 1.0  # half Table 3's fluctuation widths (2.0 x 1.4 x 1.9 mm), as paths.py
    tip_noise_mm: float = 0.8
    frame_drop: float = 3 / 88  # finger-tap-54fps: 3 of 88 frame intervals 1.5-2x long
    # the tracker's single-frame jumps: grab.json 24-27 mm, test-paddle-rightwards 27 mm, the 10-30 mm
    jump_mm: tuple[float, float] = (10.0, 30.0)
    frame_rates: tuple[float, ...] = (60.0, 90.0, 115.0, 200.0)  # the Leap's tracking modes
    loss_ms: tuple[float, float] = (30.0, 100.0)
    roll_deg: float = 20.0  # wrist roll during a tap, +-
    # the real double tap's splice gaps (s): up to Table 4's longest double tap, inside which both lowest
    # points lie
    splice_gaps_s: tuple[float, ...] = (0.2, 0.3, max(TABLE4_DOUBLE_TAP_MS) / 1e3)


RANGES = OperatorRanges()


def strokes(rng: np.random.Generator, r: OperatorRanges = RANGES) -> dict[str, float]:
    """One double tap drawn from the ranges: down/up times of each tap, the pause, the gap between the two
    lowest points and the depth, all in s and mm. 2 (down + up) + pause = the Table 4 duration."""
    total = rng.uniform(*r.double_tap_ms) * 1e-3
    pause = rng.uniform(*r.pause_ms) * 1e-3
    ratio = rng.uniform(*r.up_over_down)
    down = (total - pause) / (2.0 * (1.0 + ratio))
    up = ratio * down
    return {
        "total_s": total,
        "down_s": down,
        "up_s": up,
        "pause_s": pause,
        "gap_s": up + pause + down,
        "depth_mm": rng.uniform(*r.depth_mm),
    }


def _dips(frame: HandFrame) -> list[float] | None:
    if not frame.hands:
        return None
    h = frame.hands[0]
    n = np.asarray(h.palm_normal or (0.0, -1.0, 0.0), dtype=float)
    p = np.asarray(h.palm_position, dtype=float)
    by_type = {f.type: float((np.asarray(f.tip_position) - p) @ n) for f in h.fingers}
    return [by_type.get(k, float("nan")) for k in range(5)]


def measure_real_taps(frames: list[HandFrame], finger: int = 2) -> list[dict[str, Any]]:
    """Each half of a two-tap recording: the tapping finger's depth (its lowest point above its lowest dip
    within 0.4 s before), its down and up times (to the lowest dip within 0.4 s after), and how far each
    finger's dip rose over the tap as a share of the tapping finger's."""
    t = np.array([f.timestamp_us for f in frames], dtype=float) * 1e-6
    d = np.array([_dips(f) for f in frames], dtype=float)
    out = []
    mid = len(frames) // 2
    idx = np.arange(len(t))
    for a, b in ((0, mid), (mid, len(frames))):
        k = a + int(np.argmax(d[a:b, finger]))
        pre = np.flatnonzero((t >= t[k] - 0.4) & (idx <= k))
        post = np.flatnonzero((t <= t[k] + 0.4) & (idx >= k))
        j = int(pre[np.argmin(d[pre, finger])])
        e = int(post[np.argmin(d[post, finger])])
        depth = d[k, finger] - d[j, finger]
        follow = [(float(np.max(d[j : e + 1, f]) - d[j, f]) / depth) for f in range(5)]
        out.append(
            {
                "t_low_s": float(t[k] - t[0]),
                "depth_mm": float(depth),
                "down_s": float(t[k] - t[j]),
                "up_s": float(t[e] - t[k]),
                "follow": follow,
            }
        )
    return out


def palm_speeds(frames: list[HandFrame], span_s: float = 0.06) -> np.ndarray:
    """The palm's speed (mm/s) over each span of at least span_s ending at each frame."""
    t = np.array([f.timestamp_us for f in frames if f.hands], dtype=float) * 1e-6
    p = np.array([f.hands[0].palm_position for f in frames if f.hands], dtype=float)
    out = []
    for i in range(len(t)):
        j = np.flatnonzero(t[i] - t >= span_s)
        if len(j):
            out.append(float(np.linalg.norm(p[i] - p[j[-1]]) / (t[i] - t[j[-1]])))
    return np.asarray(out)
