"""Minimum-jerk strokes (Flash & Hogan 1985): the smoothest point-to-point hand movement.

x(t) = x0 + (xf - x0) s(tau), s = 10 tau^3 - 15 tau^4 + 6 tau^5, tau = t / T: zero velocity and
acceleration at both ends, a bell-shaped speed whose peak is 1.875 times the mean speed.
"""

from __future__ import annotations

import numpy as np


def shape(tau: np.ndarray | float) -> np.ndarray:
    t = np.clip(tau, 0.0, 1.0)
    return t**3 * (10.0 - 15.0 * t + 6.0 * t**2)


def shape_rate(tau: np.ndarray | float) -> np.ndarray:
    """ds/dtau; the velocity is (xf - x0) * shape_rate / T."""
    t = np.clip(tau, 0.0, 1.0)
    return 30.0 * t**2 * (1.0 - t) ** 2


def stroke_duration_s(
    distance_mm: float, width_mm: float = 10.0, a_s: float = 0.25, b_s: float = 0.12
) -> float:
    """Fitts' law T = a + b log2(D / W + 1): the time a person takes for a reach of D to a target of
    width W. a and b are in the range reported for hand pointing (a ~0.2-0.3 s, b ~0.1-0.15 s/bit)."""
    return a_s + b_s * float(np.log2(max(distance_mm, 0.0) / width_mm + 1.0))
