"""A labelled operator for the trigger benchmark: reaches, rests and double taps, with the ground truth.

Every trial: a minimum-jerk reach of the palm, a short rest, a double tap by the index or the middle finger
(or both together), a rest longer than the refractory time. Between trials come distractors that must not
pick: a single tap, a slow finger curl, a double tap made while the palm sweeps. Every human number comes
from benchmarks/operator_ranges.py (Table 4's double-tap durations, the real taps' depth, stroke times and
followers, the recording's palm drift and frame drops), none from the detector's config: the double tap's
duration 312-367 ms fixes its strokes (down 64-100 ms) and the gap between its lowest points (0.16-0.20 s).
The palm drifts slowly (0-45 mm/s) through each rest and tap, plus tremor and sensor noise (1 mm palm,
0.8 mm tips). The frame rate is the caller's (the Leap's 60, 90, 115, 200 fps modes) or 54 / 110 fps (the
recordings'); frame intervals jitter by `jitter` and a share of frames is dropped as the recording drops them.

The labels are what the benchmark needs: each double tap's two lowest points, and the distractors' times.
(palmpick's hand engineer builds a general synthetic operator in hand/sources; this one only serves the
trigger figures.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from palmpick.benchmarks.operator_ranges import RANGES, OperatorRanges, strokes
from palmpick.fields import vec3
from palmpick.hand.frame import Finger, Hand, HandFrame, InteractionBox
from palmpick.signal.paths import min_jerk

# Fingertips relative to a palm-down right palm (+x right, +z toward the operator), Leap mm.
REST_TIPS = np.array(
    [[-55.0, 10.0, -20.0], [-25.0, 5.0, -80.0], [0.0, 5.0, -88.0], [20.0, 5.0, -80.0], [40.0, 5.0, -65.0]]
)
FINGERS = ("thumb", "index", "middle", "ring", "pinky")


def _dip(t: np.ndarray, t_low: float, depth: float, down: float, up: float) -> np.ndarray:
    out = np.zeros_like(t)
    a = (t >= t_low - down) & (t <= t_low)
    out[a] = depth * 0.5 * (1 - np.cos(np.pi * (t[a] - (t_low - down)) / down))
    b = (t > t_low) & (t <= t_low + up)
    out[b] = depth * 0.5 * (1 + np.cos(np.pi * (t[b] - t_low) / up))
    return out


@dataclass
class Session:
    frames: list[HandFrame]
    double_taps: list[tuple[int, int]]  # (first lowest, second lowest) device us, one per trial
    distractors: list[tuple[str, int]] = field(default_factory=list)  # (kind, device us)
    fps: float = 110.0

    @property
    def duration_s(self) -> float:
        return (self.frames[-1].timestamp_us - self.frames[0].timestamp_us) * 1e-6


def session(
    seed: int,
    trials: int = 10,
    fps: float | None = None,
    t0_us: int = 2_000_000_000,
    jitter: float = 0.05,
    drop: float | None = None,
    ranges: OperatorRanges = RANGES,
) -> Session:
    rng = np.random.default_rng(seed)
    fps = float(fps if fps is not None else rng.choice([54.0, 110.0]))
    drop = ranges.frame_drop if drop is None else drop
    palm_keys: list[tuple[float, np.ndarray]] = []  # (time, palm) knots of the palm path
    dips: list[tuple[int, float, float, float, float]] = []  # (finger, t_low, depth, down, up)
    sweeps: list[tuple[float, float, np.ndarray]] = []  # (start, end, velocity) of sweeping palm moves
    drifts: list[tuple[float, float, np.ndarray]] = []  # slow drift of the palm through rests and taps
    labels: list[tuple[float, float]] = []
    distractors: list[tuple[str, float]] = []
    t = 0.5
    p = np.array([0.0, 200.0, 0.0])
    palm_keys.append((0.0, p.copy()))
    finger_ids = {"index": 1, "middle": 2}

    def tap(t_low: float, fingers: list[int], depth: float, down: float, up: float) -> None:
        for k, f in enumerate(fingers):
            dips.append((f, t_low + 0.01 * k, depth * (1.0 if k == 0 else rng.uniform(0.7, 1.0)), down, up))
        for f in range(5):  # the fingers on the little finger's side follow; thumb and index hardly move
            if f in fingers:
                continue
            share = ranges.neighbour_follow if f > max(fingers) else ranges.far_follow
            dips.append((f, t_low + 0.02, depth * rng.uniform(*share), down, up))

    def drift(a: float, b: float) -> None:
        v = rng.normal(size=3)
        drifts.append((a, b, v / np.linalg.norm(v) * rng.uniform(*ranges.palm_drift_mm_s)))

    for _ in range(trials):
        # reach somewhere in the box
        q = np.array([rng.uniform(-90, 90), rng.uniform(120, 280), rng.uniform(-55, 55)])
        dur = rng.uniform(0.5, 1.0)
        palm_keys.append((t, p.copy()))
        palm_keys.append((t + dur, q.copy()))
        t += dur + rng.uniform(0.3, 0.8)
        p = q
        names = [str(rng.choice(ranges.fingers))] if rng.uniform() < 0.7 else list(ranges.fingers)
        fingers = [finger_ids[n] for n in names]
        st = strokes(rng, ranges)
        low1 = t + st["down_s"]
        tap(low1, fingers, st["depth_mm"], st["down_s"], st["up_s"])
        tap(low1 + st["gap_s"], fingers, st["depth_mm"] * rng.uniform(0.85, 1.0), st["down_s"], st["up_s"])
        drift(t - 0.3, t + st["total_s"] + 0.3)
        labels.append((low1, low1 + st["gap_s"]))
        t += st["total_s"] + 1.3
        kind = rng.choice(["single", "curl", "sweep"])
        if kind == "single":
            s1 = strokes(rng, ranges)
            tap(t, [int(rng.choice([1, 2, 3]))], s1["depth_mm"], s1["down_s"], s1["up_s"])
            drift(t - 0.3, t + 0.5)
            distractors.append(("single", t))
            t += 1.2
        elif kind == "curl":  # a slow curl and back, 0.8 s each way
            dips.append((int(rng.choice([1, 2, 3])), t + 0.8, rng.uniform(*ranges.depth_mm), 0.8, 0.8))
            distractors.append(("curl", t + 0.8))
            t += 2.0
        else:  # a double tap while the palm sweeps at 250-400 mm/s: not a request
            v = rng.normal(size=3)
            v[1] *= 0.3
            v *= rng.uniform(250, 400) / np.linalg.norm(v)
            sweeps.append((t - 0.3, t + 0.6, v))
            s2 = strokes(rng, ranges)
            f = [int(rng.choice([1, 2]))]
            tap(t, f, s2["depth_mm"], s2["down_s"], s2["up_s"])
            tap(t + s2["gap_s"], f, s2["depth_mm"], s2["down_s"], s2["up_s"])
            distractors.append(("sweep", t))
            t += 1.6
    t_end = t + 0.5
    n = int(t_end * fps)
    # frame intervals jitter, as a real service's do, and a few frames are dropped (1.5-2 intervals long)
    steps = (1.0 + jitter * rng.uniform(-1, 1, n - 1)) / fps
    dropped = rng.uniform(size=n - 1) < drop
    steps[dropped] *= rng.choice([1.5, 2.0], size=int(dropped.sum()))
    ts = np.concatenate([[0.0], np.cumsum(steps)])
    # palm: piecewise minimum-jerk between knots, holding between them, plus sweeps and tremor
    palm = np.empty((n, 3))
    knots = sorted(palm_keys, key=lambda k: k[0])
    pos = knots[0][1].copy()
    palm[:] = pos
    for (ta, pa), (tb, pb) in zip(knots[:-1], knots[1:], strict=True):
        if tb <= ta or np.array_equal(pa, pb):
            continue
        m = ts >= ta
        s = np.clip((ts[m] - ta) / (tb - ta), 0, 1)
        palm[m] = pa + (pb - pa) * min_jerk(s)[:, None]
    for a, b, v in sweeps:  # out and back (sin^2), so the hand stays in the box; peak speed |v|
        m = (ts >= a) & (ts <= 2 * b - a)
        palm[m] += (2.0 * (b - a) / np.pi * np.sin(np.pi * (ts[m] - a) / (2.0 * (b - a))) ** 2)[:, None] * v
    for a, b, v in drifts:  # drift out and back (sin^2, peak speed |v|): the next reach starts where it was
        m = (ts >= a) & (ts <= b)
        palm[m] += ((b - a) / np.pi * np.sin(np.pi * (ts[m] - a) / (b - a)) ** 2)[:, None] * v
    tremor = 0.4 * np.sin(2 * np.pi * 9.0 * ts + rng.uniform(0, 6.28))[:, None] * rng.normal(size=3)
    truth_palm = palm + tremor
    dip = np.zeros((n, 5))
    for k, tl, depth, down, up in dips:
        dip[:, k] += _dip(ts, tl, depth, down, up)
    frames = []
    box = InteractionBox((0.0, 200.0, 0.0), (235.247, 235.247, 147.751))
    palm_noise = rng.normal(0, ranges.palm_noise_mm, (n, 3))
    tip_noise = rng.normal(0, ranges.tip_noise_mm, (n, 5, 3))
    for i in range(n):
        pp = truth_palm[i] + palm_noise[i]
        tips = truth_palm[i] + REST_TIPS + np.column_stack([np.zeros(5), -dip[i], np.zeros(5)]) + tip_noise[i]
        vel = (truth_palm[min(i + 1, n - 1)] - truth_palm[max(i - 1, 0)]) / max(
            ts[min(i + 1, n - 1)] - ts[max(i - 1, 0)], 1e-6
        )
        hand_fingers = tuple(
            Finger(
                type=k,
                id=10 + k,
                tip_position=vec3(tips[k]),
                tip_velocity=None,
                direction=(0.0, 0.0, -1.0),
                extended=True,
            )
            for k in range(5)
        )
        hand = Hand(
            id=1,
            side="right",
            confidence=1.0,
            palm_position=vec3(pp),
            palm_velocity=vec3(vel),
            palm_normal=(0.0, -1.0, 0.0),
            direction=(0.0, 0.0, -1.0),
            grab_strength=0.0,
            pinch_strength=0.0,
            fingers=hand_fingers,
        )
        frames.append(
            HandFrame(
                timestamp_us=t0_us + int(round(ts[i] * 1e6)), frame_id=i, hands=(hand,), interaction_box=box
            )
        )
    us = lambda s: t0_us + int(round(s * 1e6))  # noqa: E731
    return Session(frames, [(us(a), us(b)) for a, b in labels], [(k, us(s)) for k, s in distractors], fps)


def lowest_gap_ms(first_us: int, second_us: int) -> float:
    return (second_us - first_us) / 1e3 if math.isfinite(first_us) else float("nan")
