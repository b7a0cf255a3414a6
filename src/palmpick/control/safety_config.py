"""The [safety] section: the moving speed (the paper's settings window, 2.8.3), margins and keep-out boxes.

Keep-out boxes are axis-aligned in the robot base frame {0} (metres): the pedestal, the basket, the
ground, and any box a user adds. The safety layer (control/safety.py) checks them on every target and
along every motion.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from palmpick.errors import ConfigError
from palmpick.fields import is_finite_vector, number, reject_unknown, table

_KEYS = {
    "moving_speed_deg_s",
    "limit_margin_deg",
    "max_step_dt_s",
    "hand_margin_mm",
    "min_confidence",
    "pick_max_error_deg",
    "link_radius_m",
    "ground_z_m",
    "keepout",
}


def _num(raw: Mapping[str, Any], key: str, field: str, default: float, lo: float, hi: float) -> float:
    return number(raw.get(key, default), f"{field}.{key}", lo=lo, hi=hi)


def _vec3(raw: Mapping[str, Any], key: str, field: str) -> tuple[float, float, float]:
    v = raw.get(key)
    if not is_finite_vector(v, 3):
        raise ConfigError(f"{field}.{key}", f"must be [x, y, z] in metres, got {v!r}")
    return (float(v[0]), float(v[1]), float(v[2]))


@dataclass(frozen=True)
class KeepOutBox:
    name: str
    min_m: tuple[float, float, float]
    max_m: tuple[float, float, float]

    @classmethod
    def from_dict(cls, raw: object, field: str) -> KeepOutBox:
        raw = table(raw, field)
        reject_unknown(raw, {"name", "min_m", "max_m"}, field)
        name = raw.get("name")
        if not isinstance(name, str) or not name:
            raise ConfigError(f"{field}.name", f"must be a non-empty string, got {name!r}")
        lo, hi = _vec3(raw, "min_m", field), _vec3(raw, "max_m", field)
        if not all(a < b for a, b in zip(lo, hi, strict=True)):
            raise ConfigError(f"{field}.max_m", f"must exceed min_m on every axis ({lo} .. {hi})")
        return cls(name=name, min_m=lo, max_m=hi)


@dataclass(frozen=True)
class SafetyConfig:
    moving_speed_deg_s: float = 60.0  # per joint; the servo's own top speed caps it too
    limit_margin_deg: float = 0.5  # commands stay this far inside the joint limits
    max_step_dt_s: float = 0.05  # after a gap (lost frames), a step is bounded as if this much time passed
    # a palm this far outside the interaction box (on any axis) holds the arm: the one such margin
    hand_margin_mm: float = 30.0
    min_confidence: float = 0.2  # below it the hand counts as lost (Leap v2+ "confidence")
    pick_max_error_deg: float = 3.0  # no pick while any joint is further than this from its target
    link_radius_m: float = 0.025  # the arm's links as capsules of this radius for the keep-out check
    ground_z_m: float = -0.40  # the floor in frame {0}: the base stands on a pedestal this high
    keepout: tuple[KeepOutBox, ...] = field(default_factory=tuple)

    @classmethod
    def from_dict(cls, raw: Mapping[str, Any] | None, field: str = "safety") -> SafetyConfig:
        raw = table(raw, field)
        reject_unknown(raw, _KEYS, field)
        d = cls()
        boxes_raw = raw.get("keepout", [])
        if not isinstance(boxes_raw, list):
            raise ConfigError(f"{field}.keepout", "must be a list of boxes")
        boxes = tuple(KeepOutBox.from_dict(b, f"{field}.keepout[{i}]") for i, b in enumerate(boxes_raw))
        names = [b.name for b in boxes]
        if len(set(names)) != len(names):
            raise ConfigError(f"{field}.keepout", f"box names must differ, got {names}")
        return cls(
            moving_speed_deg_s=_num(raw, "moving_speed_deg_s", field, d.moving_speed_deg_s, 1.0, 1000.0),
            limit_margin_deg=_num(raw, "limit_margin_deg", field, d.limit_margin_deg, 0.0, 10.0),
            max_step_dt_s=_num(raw, "max_step_dt_s", field, d.max_step_dt_s, 0.001, 1.0),
            hand_margin_mm=_num(raw, "hand_margin_mm", field, d.hand_margin_mm, 0.0, 500.0),
            min_confidence=_num(raw, "min_confidence", field, d.min_confidence, 0.0, 1.0),
            pick_max_error_deg=_num(raw, "pick_max_error_deg", field, d.pick_max_error_deg, 0.1, 45.0),
            link_radius_m=_num(raw, "link_radius_m", field, d.link_radius_m, 0.0, 0.2),
            ground_z_m=_num(raw, "ground_z_m", field, d.ground_z_m, -5.0, 0.0),
            keepout=boxes,
        )

    def box(self, name: str) -> KeepOutBox | None:
        return next((b for b in self.keepout if b.name == name), None)
