"""Eq. (28) read backwards: where a palm goes to point the arm at a place (the operator's model of the mapping)."""

from __future__ import annotations

import math

import numpy as np

from palmpick.mapping import MappingConfig


def palm_for_target(target_m, cfg: MappingConfig) -> np.ndarray:
    """The palm (Leap mm) whose eq. (28) target is target_m (frame {0}, m): the normalised form over the
    configured box, clipped to the box. A person learns this by watching; the operators use it on what
    they believe (human.py) or on the truth (oracle.py)."""
    x, y, z = (float(v) for v in target_m)
    theta = math.degrees(math.atan2(y, x))
    r = math.hypot(x, y)
    c = np.asarray(cfg.box_center_mm, dtype=float)
    half = np.asarray(cfg.box_size_mm, dtype=float) / 2
    lo, hi = c - half, c + half
    u = np.array(
        [
            1.0 - (cfg.theta_end_deg - theta) / (cfg.theta_end_deg - cfg.theta_start_deg),
            1.0 - (cfg.z_top_m - z) / (cfg.z_top_m - cfg.z_bottom_m),
            (cfg.r_far_m - r) / (cfg.r_far_m - cfg.r_near_m),
        ]
    )
    return lo + np.clip(u, 0.0, 1.0) * (hi - lo)
