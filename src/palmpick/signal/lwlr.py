"""The paper's locally weighted linear regression smoother (2.7, eqs. 23-26).

Around an evaluation time t, fit y = theta0 + theta1 (t_i - t) to the window's samples by weighted least squares
(eq. 23) with Gaussian weights w_i = exp(-(t_i - t)^2 / (2 tau^2)) (eqs. 24-25) and output the fit at t (eq. 26).
The independent variable is the sample time (seconds), the dependent one each palm axis.

- centred (the paper: "a segment of data before and after the center point"): the window is the last
  2h+1 samples and the output is the estimate at the middle one, so it arrives h frames late: h / fps
  (5 frames = 45 ms at 110 fps, 87 ms at 57.5 fps). A linear fit has no lag of its own on a ramp, so this
  delay is all of its lag.
- causal: the window is the last n samples and the fit is evaluated at the newest; no delay on a ramp, but
  a one-sided linear fit extrapolates noise, so it smooths less for the same window.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from palmpick.signal.base import check_sample


class LWLR:
    def __init__(self, window: int = 11, tau_s: float = 0.03, centred: bool = True):
        if not isinstance(window, int) or window < 3:
            raise ValueError(f"LWLR window must be an integer >= 3 samples, got {window!r}")
        if centred and window % 2 == 0:
            raise ValueError(f"a centred LWLR window must be odd, got {window}")
        if not (math.isfinite(tau_s) and tau_s > 0):
            raise ValueError(f"LWLR tau_s must be > 0 s, got {tau_s!r}")
        self.window = window
        self.tau_s = tau_s
        self.centred = centred
        self.reset()

    def reset(self) -> None:
        self._t: deque[int] = deque(maxlen=self.window)
        self._y: deque[np.ndarray] = deque(maxlen=self.window)

    @property
    def delay_frames(self) -> int:
        """Frames between a sample's arrival and the output that estimates it (the future half-window)."""
        return self.window // 2 if self.centred else 0

    def update(self, t_us: int, xyz: np.ndarray) -> np.ndarray:
        x = check_sample(t_us, xyz, self._t[-1] if self._t else None)
        self._t.append(int(t_us))
        self._y.append(x)
        n = len(self._t)
        if n == 1:
            return x.copy()
        t = np.fromiter(self._t, dtype=float, count=n) * 1e-6
        y = np.stack(self._y)
        # centred: evaluate at the middle of the (growing, then full) window; causal: at the newest sample
        t_eval = t[(n - 1) // 2] if self.centred else t[-1]
        u = t - t_eval
        w = np.exp(-(u * u) / (2.0 * self.tau_s * self.tau_s))  # eq. 24
        s0, s1, s2 = w.sum(), (w * u).sum(), (w * u * u).sum()
        wy = w[:, None] * y
        t0, t1 = wy.sum(axis=0), (u[:, None] * wy).sum(axis=0)
        det = s0 * s2 - s1 * s1
        if det <= 1e-18 * max(s0 * s2, 1e-300):
            return t0 / s0  # all weight on one instant: the weighted mean
        slope = (s0 * t1 - s1 * t0) / det  # normal equations of eq. 23
        return (t0 - slope * s1) / s0  # eq. 26 at u = 0
