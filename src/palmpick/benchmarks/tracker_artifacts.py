"""What a real tracker does to a hand stream, injected into labelled frames for the trigger evaluation.

Each artifact takes the frames, the labelled double taps ((first lowest, second lowest) device us) and a
seeded generator, and returns new frames (timestamps kept unless the artifact is about them). Placement puts
one artifact inside every double tap, between its first tap's descent and its second lowest point (that is
where one does harm), and, for the single-frame ones, more at random elsewhere. Sizes come from
benchmarks/operator_ranges.py:

- jump_hand: one frame with the whole hand 10-30 mm away (the Leap re-fitting its hand model; grab.json
  jumps 24-27 mm); jump_palm: the palm alone; jump_tip: one fingertip alone;
- jitter: each timestamp off by up to +-15 % of a frame interval, and 10 % of frames dropped (the
  recordings drop ~3 %);
- new_id: the hand re-acquired under a new id (and new pointable ids) between the two taps;
- lost: the hand gone for 30-100 ms near a tap (frames without hands);
- confidence: confidence 0.1-0.3 for 50-200 ms with three times the noise;
- roll: the wrist rolls +-20 deg about the hand's direction at 1-3 Hz, tips and normal with it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from palmpick.benchmarks.operator_ranges import RANGES
from palmpick.hand.frame import HandFrame

Labels = list[tuple[int, int]]
Artifact = Callable[[list[HandFrame], Labels, np.random.Generator], list[HandFrame]]


def _add(p, delta) -> tuple[float, float, float] | None:
    return None if p is None else tuple(float(v) for v in np.asarray(p, dtype=float) + delta)


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def _inside(frames: list[HandFrame], labels: Labels, rng: np.random.Generator, before_us: int = 120_000):
    """One frame index inside each double tap (first descent .. second lowest point), with a hand."""
    ts = np.array([f.timestamp_us for f in frames], dtype=np.int64)
    out = []
    for a, b in labels:
        cand = np.flatnonzero((ts >= a - before_us) & (ts <= b) & np.array([bool(f.hands) for f in frames]))
        if len(cand):
            out.append(int(rng.choice(cand)))
    return out


def _elsewhere(frames: list[HandFrame], rng: np.random.Generator, per_s: float = 0.3) -> list[int]:
    dur = (frames[-1].timestamp_us - frames[0].timestamp_us) * 1e-6
    k = rng.poisson(per_s * dur)
    return [int(i) for i in rng.choice(len(frames), size=min(k, len(frames)), replace=False)]


def _jump(kind: str) -> Artifact:
    def apply(frames, labels, rng):
        out = list(frames)
        for i in sorted(set(_inside(frames, labels, rng) + _elsewhere(frames, rng))):
            f = out[i]
            if not f.hands:
                continue
            delta = _unit(rng) * rng.uniform(*RANGES.jump_mm)
            hands = []
            for h in f.hands:
                if kind == "hand":
                    fingers = tuple(replace(x, tip_position=_add(x.tip_position, delta)) for x in h.fingers)
                    h = replace(h, palm_position=_add(h.palm_position, delta), fingers=fingers)
                elif kind == "palm":
                    h = replace(h, palm_position=_add(h.palm_position, delta))
                else:  # one fingertip: the tapping ones (index, middle) half the time
                    k = int(rng.choice([1, 2])) if rng.uniform() < 0.5 else int(rng.integers(0, 5))
                    fingers = tuple(
                        replace(x, tip_position=_add(x.tip_position, delta)) if x.type == k else x
                        for x in h.fingers
                    )
                    h = replace(h, fingers=fingers)
                hands.append(h)
            out[i] = replace(f, hands=tuple(hands))
        return out

    return apply


def jitter(frames, labels, rng, spread: float = 0.3, drop: float = 0.1):
    """Each timestamp off its sample's time by up to `spread` of a frame interval (positions as they were:
    the tracker dates the frame wrongly, it does not accumulate), and a share `drop` of frames dropped."""
    keep = [f for i, f in enumerate(frames) if i == 0 or rng.uniform() >= drop]
    ts = np.array([f.timestamp_us for f in keep], dtype=np.int64)
    dt = float(np.median(np.diff(ts)))
    new = ts + np.round(spread * dt * rng.uniform(-0.5, 0.5, len(ts))).astype(np.int64)
    # +-15 % of an interval each way cannot reorder two frames an interval apart
    return [replace(f, timestamp_us=int(t)) for f, t in zip(keep, new, strict=True)]


def new_id(frames, labels, rng):
    """From a point between the two taps of each double tap on, the hand has a new id (as the Leap gives a
    re-acquired hand), its pointables new ids too."""
    ts = np.array([f.timestamp_us for f in frames], dtype=np.int64)
    switches = sorted(int(np.searchsorted(ts, a + (b - a) * rng.uniform(0.3, 0.7))) for a, b in labels)
    out, bump = [], 0
    for i, f in enumerate(frames):
        while switches and i >= switches[0]:
            switches.pop(0)
            bump += 1
        if bump and f.hands:
            hands = tuple(
                replace(
                    h,
                    id=h.id + 100 * bump,
                    fingers=tuple(replace(x, id=x.id + 1000 * bump) for x in h.fingers),
                )
                for h in f.hands
            )
            f = replace(f, hands=hands)
        out.append(f)
    return out


def lost(frames, labels, rng):
    """The hand gone for 30-100 ms, starting anywhere from 0.15 s before the first lowest point to 0.05 s
    after the second."""
    ts = np.array([f.timestamp_us for f in frames], dtype=np.int64)
    gone = np.zeros(len(frames), dtype=bool)
    for a, b in labels:
        start = rng.uniform(a - 150_000, b + 50_000)
        gone |= (ts >= start) & (ts < start + rng.uniform(*RANGES.loss_ms) * 1e3)
    return [replace(f, hands=()) if g else f for f, g in zip(frames, gone, strict=True)]


def confidence(frames, labels, rng):
    """Confidence 0.1-0.3 for 50-200 ms inside each double tap, with 2 mm more noise on palm and tips."""
    ts = np.array([f.timestamp_us for f in frames], dtype=np.int64)
    low = np.zeros(len(frames), dtype=bool)
    for a, b in labels:
        start = rng.uniform(a - 150_000, b)
        low |= (ts >= start) & (ts < start + rng.uniform(50_000, 200_000))
    out = []
    for f, lo in zip(frames, low, strict=True):
        if lo and f.hands:
            c = float(rng.uniform(0.1, 0.3))
            hands = tuple(
                replace(
                    h,
                    confidence=c,
                    palm_position=_add(h.palm_position, rng.normal(0, 2.0, 3)),
                    fingers=tuple(
                        replace(x, tip_position=_add(x.tip_position, rng.normal(0, 2.0, 3)))
                        for x in h.fingers
                    ),
                )
                for h in f.hands
            )
            f = replace(f, hands=hands)
        out.append(f)
    return out


def _rot(axis: np.ndarray, ang: float) -> np.ndarray:
    x, y, z = axis / np.linalg.norm(axis)
    c, s = math.cos(ang), math.sin(ang)
    return np.array(
        [
            [c + x * x * (1 - c), x * y * (1 - c) - z * s, x * z * (1 - c) + y * s],
            [y * x * (1 - c) + z * s, c + y * y * (1 - c), y * z * (1 - c) - x * s],
            [z * x * (1 - c) - y * s, z * y * (1 - c) + x * s, c + z * z * (1 - c)],
        ]
    )


def roll(frames, labels, rng):
    """The wrist rolls +-20 deg about the hand's direction through the palm, at 1-3 Hz: the tips and the
    palm normal turn with it (a real roll, which moves the tips by up to ~15 mm)."""
    f_hz, phase = rng.uniform(1.0, 3.0), rng.uniform(0, 2 * math.pi)
    t0 = frames[0].timestamp_us
    out = []
    for f in frames:
        if not f.hands:
            out.append(f)
            continue
        ang = math.radians(RANGES.roll_deg) * math.sin(
            2 * math.pi * f_hz * (f.timestamp_us - t0) * 1e-6 + phase
        )
        hands = []
        for h in f.hands:
            r = _rot(np.asarray(h.direction or (0.0, 0.0, -1.0), dtype=float), ang)
            p = np.asarray(h.palm_position, dtype=float)
            n = h.palm_normal and tuple(float(v) for v in r @ np.asarray(h.palm_normal))
            fingers = tuple(
                replace(x, tip_position=tuple(float(v) for v in p + r @ (np.asarray(x.tip_position) - p)))
                for x in h.fingers
            )
            hands.append(replace(h, palm_normal=n, fingers=fingers))
        out.append(replace(f, hands=tuple(hands)))
    return out


ARTIFACTS: dict[str, Artifact] = {
    "jump_hand": _jump("hand"),
    "jump_palm": _jump("palm"),
    "jump_tip": _jump("tip"),
    "jitter": jitter,
    "new_id": new_id,
    "lost": lost,
    "confidence": confidence,
    "roll": roll,
}
