"""Taps and double taps seen on the host, from finger motion relative to the palm.

Today's Ultraleap service sends no gestures, and the old service's KeyTap fired on every wave and flap (24
false ones in ../shared/data/leap), so palmpick finds taps itself:

- The dip of a finger is its tip's offset from the palm centre along the palm normal, d = (tip - palm) . n
  (n points out of the palm, down for a palm-down hand). Moving the whole hand, or flapping it at the wrist,
  leaves d nearly unchanged; only a finger bending toward the palm changes it.
- A tap is a quick dip and back (Leap's KeyTap: min down speed 50 mm/s over 0.1 s history, 3 mm min distance;
  palmpick asks more of the motion because its noise floor is ~1 mm): d rises by `min_depth_mm` ..
  `max_depth_mm` within `max_down_s`, at least `min_down_speed_mm_s` from its 20 % to its 80 % level, peaks
  (the tip's lowest point), and falls back by max(`min_return_mm`, `return_frac` x depth) within `max_up_s`. It is
  recognised at that return, which is what costs latency: ~20-90 ms after the lowest point.
- A tap's onset is where its finger left its rest (`motion_start`): the last sample within two noise sigmas
  of the rest level, so a still finger's last unmoved frame and a noisy one's within ~2 frames at 110 fps.
  It starts the double-tap duration of Table 4 and the palm gate's window; the 20 % level it replaced
  dated every onset 1-9 frames late (later for slower strokes).
- The palm must stay slow during the tap (`max_palm_speed_mm_s` over onset..recognition): a sweeping,
  waving or clapping hand produces dips but not taps. The gate is the maximum over the window of a running
  median of the palm's speed over `palm_gate_median` successive spans: a bad palm sample spoils the span that
  ends at it and the one that starts there, a span apart; two adjacent bad ones two neighbouring spans. A
  median of 5 outvotes both, so one or two bad frames the outlier stage let through cannot veto a tap, while
  a sweep, a wave or a flap stays fast over several spans and still vetoes it (flapping.json's fastest
  median is 157 mm/s against the 150 gate: the thinnest margin in the recordings).
- The detector sees a cleaned hand (palmpick.signal.outliers.HandOutliers, its own stage, whatever the
  configurable [filter] stages are): a frame whose palm departs from its constant-velocity prediction by
  more than `outlier_jump_mm` + 0.5 `outlier_accel_mm_s2` dt^2 (the tracker re-fitting its hand model
  10-30 mm away) is rejected for that hand, for the fingertips' dips and the palm gate alike, up to
  `outlier_max_hold` frames in a row (then it is a real displacement); a jump small enough to pass is found
  at the next frame and its palm leaves the gate. A single fingertip sample whose dip stands more than
  `tip_spike_mm` above (or below) both its neighbours (each at most `tip_spike_gap_s` away) is clipped to
  the nearer neighbour when the next sample arrives (no latency: a tap is judged only on its way back up),
  and a sample breaking away toward the palm waits one frame before it may end a tap: a one-frame spike is
  no tap and cuts none in two, while a real tap's lowest point sits within ~1 mm of its neighbours in the
  recordings (5-9 mm only for a 30 mm, 50 ms stroke at 54 fps, which the clip then measures a few mm
  shallower). Both are counted (`rejected_frames`, `clipped_tips`, `rejected_per_s`), never dropped
  silently.
- A tap's depth is measured between levels, the medians over `level_span_s` around its lowest point and
  around the rest's minimum, not between single samples (at 200 fps noise alone spanned ~8 mm), and a tap
  has width: the sample before its lowest point already lies in its top half (a one-sample bump of noise,
  or a spike riding the start of a stroke, has it at the bottom).
- Dips of several fingers of one hand are one tap (fingers merged) when each bottoms out within `group_s` of
  another finger of the tap and the whole tap spans at most 2 `group_s`: in finger-tap-54fps's second tap the
  index, middle, ring and pinky bottom out in turn over 0.36 s. A finger already in a tap that dips again
  starts a new tap.
- A double tap is two taps of one hand that share a finger whose two lowest points lie `min_gap_s` ..
  `window_s` apart, the deeper at most `max_depth_ratio` (3) times the shallower, both measured below the
  lower of the finger's two rests: a double tap repeats one stroke (the real taps: 41.8 and 34.5 mm), while
  an 8 mm flicker of noise beside a real 35 mm tap of a following finger made a false pick at 60 fps; and in
  a quick double tap the finger need not come all the way back between the strokes, so the second is not
  measured from where it turned. A tap is used by at most one double tap.
- A frame whose timestamp does not advance, or with a non-finite palm or fingertip, raises SignalError and
  changes nothing.

Finger identity: a finger is its `type` (v6 data; v1 types are inferred by palmpick.hand.fingers), or its
pointable id when the type is unknown (-1). A hand is its side, or its id when the side is unknown (v1).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from palmpick.hand.frame import Hand, HandFrame
from palmpick.signal.base import SignalError
from palmpick.signal.outliers import HandOutliers
from palmpick.signal.tap_config import TapConfig


@dataclass
class Tap:
    hand: str
    lows_us: dict[str, int]  # finger -> the timestamp of its lowest point in this tap
    t_onset_us: int  # where the first finger started down
    t_detect_us: int  # the frame at which the tap was recognised
    depth_mm: float
    used: bool = False
    # finger -> (its rest level, its lowest point's level) in dip mm: a double tap compares one finger's two
    # strokes against a common rest (_alike)
    levels: dict[str, tuple[float, float]] = field(default_factory=dict)

    @property
    def fingers(self) -> set[str]:
        return set(self.lows_us)

    @property
    def t_low_us(self) -> int:
        return min(self.lows_us.values())

    def as_event(self) -> dict:
        return {
            "type": "tap",
            "timestamp": self.t_detect_us,
            "fingers": sorted(self.fingers),
            "hand": self.hand,
            "lowest": self.t_low_us,
            "depth_mm": round(self.depth_mm, 1),
        }


@dataclass
class DoubleTap:
    hand: str
    fingers: set[str]  # the fingers both taps share
    first: Tap
    second: Tap
    t_us: int  # the frame at which it was recognised
    second_low_us: int  # the lowest point of a shared finger in the second tap

    @property
    def latency_us(self) -> int:
        """From the second tap's lowest point to the decision."""
        return self.t_us - self.second_low_us


@dataclass
class _FingerTrack:
    t: deque = field(default_factory=lambda: deque(maxlen=256))
    d: deque = field(default_factory=lambda: deque(maxlen=256))


FINGER_KEYS = ("thumb", "index", "middle", "ring", "pinky")


def finger_key(ftype: int, fid: int) -> str:
    return FINGER_KEYS[ftype] if 0 <= ftype < 5 else f"id{fid}"


def hand_key(hand: Hand) -> str:
    return hand.side if hand.side is not None else f"id{hand.id}"


def _median(a: np.ndarray) -> float:
    """The median of a short 1-D array, by sorting.

    np.median is avoided on purpose: its first call imports numpy's masked-array code (~0.1 s), which landed
    on the first tap of a session, inside the operator's 100 ms silence budget (the robot held on it)."""
    s = np.sort(a)
    n = len(s)
    return float(s[n // 2]) if n % 2 else 0.5 * float(s[n // 2 - 1] + s[n // 2])


def motion_start(d: np.ndarray, lo: int, level: float, first: int = 0) -> int:
    """Index of the last sample at rest before the stroke whose last sample at or below `level` is d[lo].

    The rest is the run of samples d[first..lo] since d was last above `level` (a tap before this one, if
    any). Its level is the run's median and its noise the robust spread (MAD) of its second differences,
    which noise inflates and a smooth motion (a finger still coming back from the tap before) hardly does.
    The onset is the last sample within two noise sigmas of that level: for a perfectly still finger (zero
    noise) its last unmoved sample, for a noisy one the last before the stroke rises out of the noise. The
    run's minimum alone would date a still finger's onset to the first sample of its flat stretch (up to
    the whole baseline window early) and a noisy one's to whichever sample happened to be lowest.
    """
    if not 0 <= first <= lo < len(d):
        raise ValueError(f"need 0 <= first {first} <= lo {lo} < {len(d)}")
    above = np.flatnonzero(d[first:lo] > level)
    start = first + (int(above[-1]) + 1 if len(above) else 0)
    rest = d[start : lo + 1]
    base = _median(rest)
    sigma = 0.0
    if len(rest) >= 5:
        dd = np.diff(rest, 2)
        # MAD -> sigma of a Gaussian; a second difference of white noise has sqrt(6) times its sigma
        sigma = 1.4826 * _median(np.abs(dd - _median(dd))) / math.sqrt(6.0)
    return start + int(np.flatnonzero(rest <= base + 2.0 * sigma)[-1])


class TapDetector:
    """Feed every HandFrame to `update`; it returns the taps and double taps recognised at that frame."""

    def __init__(self, cfg: TapConfig | None = None):
        self.cfg = cfg or TapConfig()
        c = self.cfg
        self.outliers = HandOutliers(c.outlier_jump_mm, c.outlier_accel_mm_s2, c.outlier_max_hold)
        self._frame_ts: deque[int] = deque(maxlen=512)  # device timestamps of the last second's frames
        self.reset()

    def reset(self) -> None:
        self._fingers: dict[tuple[str, str], _FingerTrack] = {}
        self._palms: dict[str, deque] = {}
        self._taps: dict[str, list[Tap]] = {}
        self._last_t: int | None = None
        self.outliers.reset()

    @property
    def rejected_frames(self) -> int:
        """Hand frames the outlier stage kept from the detector, since construction."""
        return self.outliers.rejected_frames

    @property
    def clipped_tips(self) -> int:
        return self.outliers.clipped_tips

    def rejected_per_s(self) -> float:
        """Rejected hand frames and clipped fingertip samples over the last second of device time."""
        return self.outliers.per_s(self._last_t) if self._last_t is not None else 0.0

    def frame_rate_hz(self) -> float:
        """The tracker's frame rate over the last second of device time (0 until two frames came)."""
        ts = self._frame_ts
        if len(ts) < 2 or ts[-1] <= ts[0]:
            return 0.0
        return (len(ts) - 1) / ((ts[-1] - ts[0]) * 1e-6)

    def palm_speed(self, hk: str, t_from_us: int) -> float:
        """Palm speed (mm/s) since t_from_us: the max of the running median of speeds over >= `speed_span_s`.

        The span keeps sensor noise out of the gate: 1 mm of palm noise over 60 ms reads as ~25 mm/s per axis,
        while a wave or a flap (>= 500 mm/s at its middle) stays far above the gate over any span this short.
        """
        span = int(self.cfg.speed_span_s * 1e6)
        hist = self._palms.get(hk)
        if not hist or len(hist) < 2:
            return 0.0
        ts = np.fromiter((h[0] for h in hist), dtype=np.int64, count=len(hist))
        ps = np.array([h[1] for h in hist])
        speeds: list[float] = []
        j = 0
        for i in range(len(ts)):
            if ts[i] < t_from_us:
                continue
            while j < i and ts[i] - ts[j + 1] >= span:
                j += 1
            if j < i and ts[i] - ts[j] >= span:
                speeds.append(float(np.linalg.norm(ps[i] - ps[j])) / ((ts[i] - ts[j]) * 1e-6))
        if not speeds:
            return 0.0
        m = min(self.cfg.palm_gate_median, len(speeds) - (1 - len(speeds) % 2))  # odd, at most all of them
        best = 0.0
        for a in range(len(speeds) - m + 1):
            best = max(best, sorted(speeds[a : a + m])[m // 2])
        return best

    @staticmethod
    def _check(frame: HandFrame, last_t: int | None) -> None:
        if last_t is not None and frame.timestamp_us <= last_t:
            raise SignalError(f"timestamp {frame.timestamp_us} us does not advance past {last_t} us")
        for hand in frame.hands:
            values = [*hand.palm_position, *(hand.palm_normal or ())]
            for f in hand.fingers:
                values.extend(f.tip_position)
            if not all(math.isfinite(v) for v in values):
                raise SignalError(f"hand {hand.id}: palm, normal and fingertips must be finite")

    def update(self, frame: HandFrame) -> tuple[list[Tap], list[DoubleTap]]:
        cfg = self.cfg
        self._check(frame, self._last_t)  # before any state changes
        t = frame.timestamp_us
        self._last_t = t
        fts = self._frame_ts
        fts.append(t)
        while t - fts[0] > 1_000_000:
            fts.popleft()
        new_taps: list[Tap] = []
        doubles: list[DoubleTap] = []
        horizon = int((cfg.max_down_s + cfg.max_up_s + 0.3) * 1e6)
        gap_us = int(cfg.tip_spike_gap_s * 1e6)
        seen_hands = set()
        for hand in frame.hands:
            hk = hand_key(hand)
            seen_hands.add(hk)
            palm = np.asarray(hand.palm_position, dtype=float)
            ph = self._palms.setdefault(hk, deque(maxlen=512))
            if ph and t - ph[-1][0] > horizon:
                ph.clear()  # the hand was gone: its old motion says nothing about now
                self.outliers.forget(hk)
            if not self.outliers.accept(hk, t, palm):
                continue  # counted there: neither this palm nor these fingertips' dips reach the detector
            if self.outliers.retro and ph:
                ph.pop()  # the frame before was the outlier: its palm leaves the gate (its dips meet the clip)
            ph.append((t, palm))
            while ph and t - ph[0][0] > horizon:
                ph.popleft()
            nx, ny, nz = hand.palm_normal if hand.palm_normal is not None else (0.0, -1.0, 0.0)
            norm = max(math.sqrt(nx * nx + ny * ny + nz * nz), 1e-9)
            nx, ny, nz = nx / norm, ny / norm, nz / norm
            px, py, pz = hand.palm_position
            for finger in hand.fingers:
                key = (hk, finger_key(finger.type, finger.id))
                tr = self._fingers.get(key)
                if tr is None:
                    tr = self._fingers[key] = _FingerTrack()
                if tr.t and t - tr.t[-1] > horizon:
                    tr.t.clear()
                    tr.d.clear()
                tx, ty, tz = finger.tip_position
                # plain floats: this runs for every finger of every frame
                d = (tx - px) * nx + (ty - py) * ny + (tz - pz) * nz
                tr.t.append(t)
                tr.d.append(d)
                while tr.t and t - tr.t[0] > horizon:
                    tr.t.popleft()
                    tr.d.popleft()
                if len(tr.d) >= 3 and t - tr.t[-2] <= gap_us and tr.t[-2] - tr.t[-3] <= gap_us:
                    self._clip(tr.d, t)
                    # a sample that breaks away from the last two by more than tip_spike_mm toward the palm may
                    # be a spike: the next sample says (the clip above); judging the return on it would cut a
                    # tap in the middle of its stroke into two
                    if 2.0 * tr.d[-2] - tr.d[-3] - d > cfg.tip_spike_mm:
                        continue
                # nothing to judge until the dip has come back by min_return_mm from its deepest point
                if max(tr.d) - d < cfg.min_return_mm:
                    continue
                tap = self._finger_tap(key, tr, t)
                if tap is None:
                    continue
                merged = self._merge(hk, tap)
                if merged is None:
                    new_taps.append(tap)
                    target = tap
                else:
                    target = merged
                dt = self._double(hk, target, t)
                if dt is not None:
                    doubles.append(dt)
        # forget fingers of hands that are not in view long enough to matter
        for key in [k for k, tr in self._fingers.items() if tr.t and t - tr.t[-1] > horizon]:
            del self._fingers[key]
        return new_taps, doubles

    @staticmethod
    def _level(d: np.ndarray, ts: np.ndarray, i: int, half_us: int) -> float:
        near = d[(ts >= ts[i] - half_us) & (ts <= ts[i] + half_us)]
        return _median(near) if len(near) > 1 else float(d[i])

    def _clip(self, dq: deque, t: int) -> None:
        """Clip the previous dip sample to its neighbours when it stands alone more than tip_spike_mm away."""
        a, b, c = dq[-3], dq[-2], dq[-1]
        lim = self.cfg.tip_spike_mm
        hi = a if a > c else c
        lo = c if a > c else a
        if b > hi + lim:
            dq[-2] = hi
        elif b < lo - lim:
            dq[-2] = lo
        else:
            return
        self.outliers.note_tip(t)

    def _finger_tap(self, key: tuple[str, str], tr: _FingerTrack, t: int) -> Tap | None:
        cfg = self.cfg
        d = np.fromiter(tr.d, dtype=float, count=len(tr.d))
        ts = np.fromiter(tr.t, dtype=np.int64, count=len(tr.t))
        if len(d) < 3:
            return None
        k = int(np.argmax(d))
        if k == len(d) - 1:
            return None  # still going down (or holding at its lowest)
        # The baseline looks 0.2 s further back than a tap may take to go down, so that a slow curl that
        # started long before is measured whole (and then fails max_down_s) instead of as its last 0.3 s.
        win = ts >= ts[k] - int((cfg.max_down_s + 0.2) * 1e6)
        win[k + 1 :] = False
        j = int(np.flatnonzero(win)[np.argmin(d[win])])
        depth = d[k] - d[j]
        back = d[k] - d[-1]
        if back < max(cfg.min_return_mm, cfg.return_frac * depth):
            return None  # not back yet
        # The motion has peaked and come back: judge it once, then forget up to the peak either way.
        for _ in range(k + 1):
            tr.t.popleft()
            tr.d.popleft()
        # Depth between levels, not single samples: the median of the samples within level_span_s / 2 of the
        # lowest point and of the window's minimum. At 200 fps the extremes of 100 noisy samples at rest lie
        # ~8 mm apart (dip noise ~1.3 mm): single samples there made taps of noise. Below 1 / level_span_s
        # fps (50 fps) each level is its one sample, as before.
        half = int(cfg.level_span_s * 5e5)
        base, peak = self._level(d, ts, j, half), self._level(d, ts, k, half)
        depth = peak - base
        if not (cfg.min_depth_mm <= depth <= cfg.max_depth_mm):
            return None
        # A tap has width: the sample before its lowest point already lies in its top half. A one-sample
        # bump (noise, or a fingertip spike riding the start of a stroke) has it at the bottom; a stroke
        # sampled at least twice in its last half-down time has it up there (a 64 ms stroke at 60 fps: the
        # frame before the lowest point is at 84 % of the depth). Judged only where both neighbours of the
        # lowest sample are frames next to it.
        gap = int(cfg.tip_spike_gap_s * 1e6)
        # (next to a loss of the hand the lowest sample seen says nothing of the stroke's width)
        if d[k - 1] < base + 0.5 * depth and ts[k] - ts[k - 1] <= gap and ts[k + 1] - ts[k] <= gap:
            return None
        # Speed of the stroke from its 20 % to its 80 % level: the window's minimum alone would date the onset
        # by whichever noisy sample happened to be lowest and make a quick tap look slow, and a 10 % level of
        # a 12 mm tap lies inside the tip's ~0.5 mm noise.
        l20, l80 = base + 0.2 * depth, base + 0.8 * depth
        lo = j + int(np.flatnonzero(d[j : k + 1] <= l20)[-1])
        hi = lo + int(np.flatnonzero(d[lo : k + 1] >= l80)[0])
        # crossing times interpolated between samples: at 54 fps whole frames would add up to 37 ms to a
        # ~50 ms rise and make a quick shallow tap look slow
        t20 = (
            ts[lo] + (ts[lo + 1] - ts[lo]) * (l20 - d[lo]) / (d[lo + 1] - d[lo])
            if d[lo + 1] > d[lo]
            else ts[lo]
        )
        t80 = (
            ts[hi - 1] + (ts[hi] - ts[hi - 1]) * (l80 - d[hi - 1]) / (d[hi] - d[hi - 1])
            if hi > lo
            else ts[hi]
        )
        rise_s = max((t80 - t20) * 1e-6, 1e-3)
        # max_down_s is judged from the 20 % level, as the recordings' taps were tuned against; the onset
        # reported (and the palm gate's start) is where the finger left its rest, found by motion_start.
        down_s = (ts[k] - ts[lo]) * 1e-6
        up_s = (t - ts[k]) * 1e-6
        if down_s > cfg.max_down_s or 0.6 * depth / rise_s < cfg.min_down_speed_mm_s or up_s > cfg.max_up_s:
            return None
        onset = motion_start(d, lo, l20, first=int(np.flatnonzero(win)[0]))
        if self.palm_speed(key[0], int(ts[onset])) > cfg.max_palm_speed_mm_s:
            return None
        return Tap(
            hand=key[0],
            lows_us={key[1]: int(ts[k])},
            t_onset_us=int(ts[onset]),
            t_detect_us=int(t),
            depth_mm=float(depth),
            levels={key[1]: (float(base), float(peak))},
        )

    def _merge(self, hk: str, tap: Tap) -> Tap | None:
        """Fold `tap` into a recent tap of the same hand: one that lacks this finger and has a finger whose
        lowest point is within group_s of this one, as long as the merged tap spans at most 2 group_s."""
        taps = self._taps.setdefault(hk, [])
        g = self.cfg.group_s * 1e6
        for prev in reversed(taps):
            lows = prev.lows_us.values()
            near = min(abs(tap.t_low_us - v) for v in lows) <= g
            span = max(*lows, tap.t_low_us) - min(*lows, tap.t_low_us)
            if near and span <= 2 * g and not (tap.fingers & prev.fingers):
                prev.lows_us.update(tap.lows_us)
                prev.depth_mm = max(prev.depth_mm, tap.depth_mm)
                prev.levels.update(tap.levels)
                return prev
        taps.append(tap)
        keep = int((self.cfg.window_s + self.cfg.group_s) * 1e6)
        self._taps[hk] = [x for x in taps if tap.t_low_us - x.t_low_us <= keep]
        return None

    def _alike(self, a: tuple[float, float] | None, b: tuple[float, float] | None) -> bool:
        """A double tap repeats one stroke: its finger's two lowest points lie within `max_depth_ratio` of
        each other in depth below the lower of the two rests. Not each below its own: in a quick double tap the
        finger need not come all the way back between the strokes (the real taps spliced 0.2 s apart return
        to ~25 mm of their 42 mm), and the second then measured 12-17 mm from where it turned, three times
        shallower, while an 8 mm flicker of noise beside a real 35 mm tap still stands alone."""
        if a is None or b is None:
            return True
        rest = min(a[0], b[0])
        da, db = a[1] - rest, b[1] - rest
        return max(da, db) <= self.cfg.max_depth_ratio * min(da, db)

    def _double(self, hk: str, second: Tap, t: int) -> DoubleTap | None:
        cfg = self.cfg
        if second.used:
            return None
        for first in self._taps.get(hk, []):
            if first is second or first.used:
                continue
            # the two lowest points of the same finger, one in each tap, must lie min_gap_s..window_s apart
            # and be alike in depth
            common = {
                f
                for f in first.fingers & second.fingers
                if cfg.min_gap_s <= (second.lows_us[f] - first.lows_us[f]) * 1e-6 <= cfg.window_s
                and self._alike(first.levels.get(f), second.levels.get(f))
            }
            if common:
                first.used = second.used = True
                low = min(second.lows_us[f] for f in common)
                return DoubleTap(hk, common, first, second, int(t), low)
        return None

    def consume_all(self) -> None:
        """Mark every remembered tap used (after a pick, no tap before it may start a new double tap)."""
        for taps in self._taps.values():
            for tap in taps:
                tap.used = True
