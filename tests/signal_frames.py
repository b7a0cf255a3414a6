"""HandFrames built in tests: a still (or moving) palm whose fingers dip on a schedule."""

from __future__ import annotations

import math

import numpy as np

from palmpick.hand.frame import Finger, Hand, HandFrame

# Fingertips relative to a palm-down right palm (x to the right, z toward the operator), Leap mm.
REST_TIPS = {
    0: (-55.0, 10.0, -20.0),
    1: (-25.0, 5.0, -80.0),
    2: (0.0, 5.0, -88.0),
    3: (20.0, 5.0, -80.0),
    4: (40.0, 5.0, -65.0),
}


def dip_profile(t: float, t_low: float, depth: float, down_s: float = 0.12, up_s: float = 0.12) -> float:
    """A tap: a smooth (raised-cosine) dip to `depth` mm at t_low and back."""
    if t_low - down_s <= t <= t_low:
        return depth * 0.5 * (1 - math.cos(math.pi * (t - (t_low - down_s)) / down_s))
    if t_low < t <= t_low + up_s:
        return depth * 0.5 * (1 + math.cos(math.pi * (t - t_low) / up_s))
    return 0.0


def make_frames(
    duration_s: float,
    dips: list[tuple[int, float, float]] = (),  # (finger type, t_low s, depth mm)
    fps: float = 110.0,
    palm_velocity: tuple[float, float, float] = (0.0, 0.0, 0.0),
    palm0: tuple[float, float, float] = (0.0, 180.0, 20.0),
    v1: bool = False,
    noise_mm: float = 0.3,
    seed: int = 0,
    down_s: float = 0.12,
    up_s: float = 0.12,
    t0_us: int = 5_000_000_000,
) -> list[HandFrame]:
    rng = np.random.default_rng(seed)
    frames = []
    n = int(duration_s * fps)
    for i in range(n):
        t = i / fps
        palm = np.asarray(palm0) + np.asarray(palm_velocity) * t
        fingers = []
        for ftype, rel in REST_TIPS.items():
            d = sum(dip_profile(t, tl, depth, down_s, up_s) for f, tl, depth in dips if f == ftype)
            tip = palm + np.asarray(rel) + np.array([0.0, -d, 0.0]) + rng.normal(0, noise_mm, 3)
            fingers.append(
                Finger(
                    type=-1 if v1 else ftype,
                    id=(1000 + 7 * ftype) if v1 else 10 + ftype,
                    tip_position=tuple(tip),
                    tip_velocity=None,
                    direction=None,
                    extended=True,
                )
            )
        hand = Hand(
            id=1,
            side=None if v1 else "right",
            confidence=1.0,
            palm_position=tuple(palm + rng.normal(0, noise_mm, 3)),
            palm_velocity=tuple(palm_velocity),
            palm_normal=(0.0, -1.0, 0.0),
            direction=(0.0, 0.0, -1.0),
            grab_strength=0.0,
            pinch_strength=0.0,
            fingers=tuple(fingers),
        )
        frames.append(HandFrame(timestamp_us=t0_us + int(round(t * 1e6)), frame_id=i, hands=(hand,)))
    return frames
