"""One Euro filter (Casiez, Roussel, Vogel, CHI 2012), in 3-D.

An exponential low-pass whose cutoff rises with speed: fc = min_cutoff + beta * |dx_hat|, alpha =
1 / (1 + tau / Te) with tau = 1 / (2 pi fc) (the paper's eq. for alpha), where dx_hat is the derivative
low-passed at d_cutoff. palmpick uses the speed's magnitude, so all three axes share one cutoff (a move along
x does not leave y heavily smoothed and lagging behind it). Te comes from the timestamps, so the filter is
right at any frame rate.
"""

from __future__ import annotations

import math

import numpy as np

from palmpick.signal.base import check_sample


def _alpha(cutoff_hz: float, dt_s: float) -> float:
    tau = 1.0 / (2.0 * math.pi * cutoff_hz)
    return 1.0 / (1.0 + tau / dt_s)


class OneEuro:
    def __init__(self, min_cutoff_hz: float = 1.0, beta: float = 0.0, d_cutoff_hz: float = 1.0):
        for name, v in (("min_cutoff_hz", min_cutoff_hz), ("d_cutoff_hz", d_cutoff_hz)):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"One Euro {name} must be > 0 Hz, got {v!r}")
        if not (math.isfinite(beta) and beta >= 0):
            raise ValueError(f"One Euro beta must be >= 0, got {beta!r}")
        self.min_cutoff_hz = min_cutoff_hz
        self.beta = beta
        self.d_cutoff_hz = d_cutoff_hz
        self.reset()

    def reset(self) -> None:
        self._x: np.ndarray | None = None
        self._dx = np.zeros(3)
        self._last_t: int | None = None

    @property
    def speed_mm_s(self) -> float:
        """The low-passed speed that sets the cutoff (0 before the second sample)."""
        return float(np.linalg.norm(self._dx))

    def update(self, t_us: int, xyz: np.ndarray) -> np.ndarray:
        x = check_sample(t_us, xyz, self._last_t)
        if self._x is None or self._last_t is None:
            self._x, self._last_t = x, int(t_us)
            return x.copy()
        dt = (int(t_us) - self._last_t) * 1e-6
        self._last_t = int(t_us)
        a_d = _alpha(self.d_cutoff_hz, dt)
        self._dx = self._dx + a_d * ((x - self._x) / dt - self._dx)
        fc = self.min_cutoff_hz + self.beta * float(np.linalg.norm(self._dx))
        self._x = self._x + _alpha(fc, dt) * (x - self._x)
        return self._x.copy()
