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

from palmpick.errors import ConfigError
from palmpick.fields import boolean, number, reject_unknown, table, vector
from palmpick.hand.frame import InteractionBox

# The Leap service's interactionBox in every v6 recording (../shared/data/leap/README.md): x, y, z widths.
DEVICE_BOX_CENTER_MM = (0.0, 200.0, 0.0)
DEVICE_BOX_SIZE_MM = (235.247, 235.247, 147.751)


@dataclass(frozen=True)
class MappingConfig:
    box_center_mm: tuple[float, float, float] = DEVICE_BOX_CENTER_MM
    box_size_mm: tuple[float, float, float] = DEVICE_BOX_SIZE_MM
    use_device_box: bool = True  # the frame's own interactionBox wins over the configured one
    theta_start_deg: float = 150.0  # at the box's left (x = cx - w/2)
    theta_end_deg: float = 30.0  # at its right
    r_far_m: float = 0.44  # at the far side of the box (z = cz - d/2, away from the operator)
    r_near_m: float = 0.24  # toward the operator
    z_bottom_m: float = -0.09
    z_top_m: float = 0.27

    def __post_init__(self) -> None:
        vector(self.box_center_mm, "mapping.box_center_mm")
        vector(self.box_size_mm, "mapping.box_size_mm", positive=True)
        boolean(self.use_device_box, "mapping.use_device_box")
        for name in ("theta_start_deg", "theta_end_deg"):
            number(getattr(self, name), f"mapping.{name}", lo=0.0, hi=180.0)
        if self.theta_start_deg == self.theta_end_deg:
            raise ConfigError("mapping.theta_end_deg", "must differ from theta_start_deg")
        number(self.r_near_m, "mapping.r_near_m", lo=0.0, lo_open=True)
        number(self.r_far_m, "mapping.r_far_m", lo=0.0, lo_open=True)
        if self.r_far_m <= self.r_near_m:
            raise ConfigError("mapping.r_far_m", f"must exceed r_near_m {self.r_near_m}, got {self.r_far_m}")
        number(self.z_bottom_m, "mapping.z_bottom_m")
        number(self.z_top_m, "mapping.z_top_m")
        if self.z_top_m <= self.z_bottom_m:
            raise ConfigError(
                "mapping.z_top_m", f"must exceed z_bottom_m {self.z_bottom_m}, got {self.z_top_m}"
            )

    @classmethod
    def from_dict(cls, raw: object, field_name: str = "mapping") -> MappingConfig:
        raw = dict(table(raw, field_name))
        if "clamp_margin_mm" in raw:
            # It once set a flag nothing acted on, beside the margin the safety layer does hold by: two
            # numbers for one quantity, free to disagree. A config that still names it is told where it went.
            raise ConfigError(
                f"{field_name}.clamp_margin_mm",
                "the hold margin outside the interaction box is [safety] hand_margin_mm (the safety layer holds"
                " the arm, the mapping only clamps): set it there and remove this key",
            )
        reject_unknown(raw, set(cls.__dataclass_fields__), field_name)
        for key in ("box_center_mm", "box_size_mm"):
            if key in raw:
                raw[key] = vector(raw[key], f"{field_name}.{key}", positive=key == "box_size_mm")
        return cls(**raw)

    @property
    def box(self) -> InteractionBox:
        return InteractionBox(center=self.box_center_mm, size=self.box_size_mm)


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

    def box_for(self, device_box: InteractionBox | None) -> InteractionBox:
        if device_box is not None and self.cfg.use_device_box and all(s > 0 for s in device_box.size):
            return device_box
        return self.cfg.box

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
