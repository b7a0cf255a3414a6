"""Interaction box -> sector-ring cylinder of the arm (paper 2.8.1, eqs. 27-28).

Eq. (27): the palm's x steers the waist angle theta, its z the radius r and its y the height z_a. Eq. (28)
normalises each coordinate over the box and scales it into the working region of Fig. 10:

    theta = theta_end - (x_end - x) / (x_end - x_start) (theta_end - theta_start)   150 deg at the box's left,
                                                                                    30 deg at its right
    r     = r_far - (z - z_start) / (z_end - z_start) (r_far - r_near)              0.44 m at the far side
                                                                                    (z_start = -depth/2 + cz),
                                                                                    0.24 m toward the operator
    z_a   = z_top - (y_end - y) / (y_end - y_start) (z_top - z_bottom)              -0.09 m at the bottom,
                                                                                    0.27 m at the top

The printed eq. (28) has (z_lend + z_l) where (z_l - z_lstart) belongs; the two agree only for a box centred at
z = 0, so the normalised form is used. The box comes from the device's `interactionBox` when the frame has one,
else from the config. A palm outside the box is clamped to its face per axis and flagged, never extrapolated;
how far outside it is (`outside_mm`) is reported. Whether that holds the arm is the safety layer's call, by
one margin, `[safety] hand_margin_mm` (control/safety.py): the mapping has none of its own.

Target: frame {0} has y0 away from the operator at theta = 90 deg and x0 to the operator's right, so
target_m = (r cos theta, r sin theta, z_a): the box's left maps to the operator's left.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from palmpick.hand.frame import InteractionBox
from palmpick.mapping_config import MappingConfig


@dataclass(frozen=True)
class MapResult:
    theta_deg: float
    r_m: float
    z_m: float
    target_m: tuple[float, float, float]
    clamped: tuple[bool, bool, bool]  # per Leap axis x, y, z: the palm was outside and was clamped
    outside_mm: float  # distance from the palm to the box (0 inside)

    def as_json(self) -> dict[str, Any]:
        return {
            "theta_deg": self.theta_deg,
            "r_m": self.r_m,
            "z_m": self.z_m,
            "target_m": list(self.target_m),
            "clamped": list(self.clamped),
        }


class Mapper:
    """Palm (Leap mm) -> waist angle, radius, height and the IK target in frame {0} (metres)."""

    def __init__(self, cfg: MappingConfig | None = None):
        self.cfg = cfg or MappingConfig()
        self.config_box = InteractionBox(center=self.cfg.box_center_mm, size=self.cfg.box_size_mm)

    def box_for(self, device_box: InteractionBox | None) -> InteractionBox:
        if device_box is not None and self.cfg.use_device_box and all(s > 0 for s in device_box.size):
            return device_box
        return self.config_box

    def map(self, palm_mm: ArrayLike, device_box: InteractionBox | None = None) -> MapResult:
        p = np.asarray(palm_mm, dtype=float).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"palm position must be 3 finite numbers (mm), got {palm_mm!r}")
        box = self.box_for(device_box)
        c = np.asarray(box.center, dtype=float)
        half = np.asarray(box.size, dtype=float) / 2.0
        lo, hi = c - half, c + half
        q = np.clip(p, lo, hi)
        cx, cy, cz = (bool(v) for v in (p < lo) | (p > hi))
        clamped = (cx, cy, cz)
        outside = float(np.linalg.norm(p - q))
        u = (q - lo) / (hi - lo)  # eq. 28's normalisation: 0 at the start face, 1 at the end face
        cfg = self.cfg
        theta = cfg.theta_end_deg - (1.0 - u[0]) * (cfg.theta_end_deg - cfg.theta_start_deg)
        r = cfg.r_far_m - u[2] * (cfg.r_far_m - cfg.r_near_m)
        z = cfg.z_top_m - (1.0 - u[1]) * (cfg.z_top_m - cfg.z_bottom_m)
        th = math.radians(theta)
        target = (float(r * math.cos(th)), float(r * math.sin(th)), float(z))
        return MapResult(float(theta), float(r), float(z), target, clamped, outside)

    def centre_target(self, device_box: InteractionBox | None = None) -> tuple[float, float, float]:
        """The picking-ready point: where the centre of the box maps (paper 2.8.2)."""
        return self.map(self.box_for(device_box).center, device_box).target_m
