"""Labelled palm paths for measuring filters: minimum-jerk reaches between rests, with sensor noise and spikes.

Each path carries its noise-free truth and the phase of every sample (rest or reach), which is what the
filter figures need (path length at rest, lag during reaches, error after settling). Noise defaults to the
paper's level: per-axis standard deviation of half the Table 3 fluctuation widths (1.0, 0.95, 0.7 mm in
Leap x, y, z), at which the paper's centred 11-frame LWLR moves ~14-16 mm/s at rest.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PAPER_NOISE_MM = (1.0, 0.95, 0.7)


@dataclass(frozen=True)
class LabelledPath:
    t_us: np.ndarray  # (N,) int64 device microseconds
    truth: np.ndarray  # (N, 3) noise-free palm, Leap mm
    measured: np.ndarray  # (N, 3) what the sensor reports
    reaching: np.ndarray  # (N,) bool: inside a reach
    rest_age_s: np.ndarray  # (N,) seconds since the last reach ended (inf before the first, 0 in a reach)

    @property
    def fps(self) -> float:
        return 1e6 / float(np.median(np.diff(self.t_us)))


def min_jerk(s: np.ndarray) -> np.ndarray:
    """Flash & Hogan minimum-jerk profile 10 s^3 - 15 s^4 + 6 s^5 on s in [0, 1]."""
    return s**3 * (10.0 - 15.0 * s + 6.0 * s * s)


def reach_path(
    seed: int = 0,
    *,
    fps: float = 110.0,
    reaches: int = 12,
    rest_s: tuple[float, float] = (1.0, 2.0),
    reach_s: tuple[float, float] = (0.4, 1.0),
    amplitude_mm: tuple[float, float] = (40.0, 150.0),
    noise_mm: tuple[float, float, float] = PAPER_NOISE_MM,
    spikes_per_s: float = 0.0,
    spike_mm: float = 25.0,
    jitter_frac: float = 0.05,
    centre: tuple[float, float, float] = (0.0, 200.0, 0.0),
    t0_us: int = 1_000_000_000,
) -> LabelledPath:
    """Rest, then `reaches` x (reach, rest), the palm staying inside a 200 x 160 x 120 mm region."""
    rng = np.random.default_rng(seed)
    c = np.asarray(centre, dtype=float)
    half = np.array([100.0, 80.0, 60.0])
    segs: list[tuple[float, np.ndarray, np.ndarray]] = []  # (duration, start, end)
    p = c.copy()
    segs.append((rng.uniform(*rest_s), p, p))
    for _ in range(reaches):
        for _try in range(100):
            d = rng.normal(size=3)
            d *= rng.uniform(*amplitude_mm) / np.linalg.norm(d)
            q = p + d
            if np.all(np.abs(q - c) <= half):
                break
        segs.append((rng.uniform(*reach_s), p, q))
        segs.append((rng.uniform(*rest_s), q, q))
        p = q
    total = sum(s[0] for s in segs)
    n = int(total * fps)
    dt = 1.0 / fps
    # frame intervals jitter a little, as a real service's do
    steps = dt * (1.0 + jitter_frac * rng.uniform(-1.0, 1.0, n))
    t = np.concatenate([[0.0], np.cumsum(steps[:-1])])
    truth = np.empty((n, 3))
    reaching = np.zeros(n, dtype=bool)
    rest_age = np.full(n, np.inf)
    start = 0.0
    last_end = -np.inf
    for dur, a, b in segs:
        m = (t >= start) & (t < start + dur)
        s = (t[m] - start) / dur
        moving = not np.array_equal(a, b)
        truth[m] = a + (b - a) * (min_jerk(s)[:, None] if moving else 0.0)
        reaching[m] = moving
        if moving:
            rest_age[m] = 0.0
            last_end = start + dur
        else:
            rest_age[m] = t[m] - last_end
        start += dur
    tail = t >= start
    truth[tail] = segs[-1][2]
    rest_age[tail] = t[tail] - last_end
    measured = truth + rng.normal(size=(n, 3)) * np.asarray(noise_mm)
    if spikes_per_s > 0:
        k = rng.poisson(spikes_per_s * total)
        idx = rng.choice(n, size=min(k, n), replace=False)
        dirs = rng.normal(size=(len(idx), 3))
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        measured[idx] += dirs * spike_mm
    t_us = (t0_us + np.round(t * 1e6)).astype(np.int64)
    return LabelledPath(t_us=t_us, truth=truth, measured=measured, reaching=reaching, rest_age_s=rest_age)
