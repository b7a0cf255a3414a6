"""Servo models as data (servo_models.toml) and their unit conversions.

Each model carries its own resolution and angle span: the AX-12A covers 300 deg in 1024 ticks, the MX-28
(Protocol 1.0) 360 deg in 4096 ticks. Nothing here assumes 360 deg for every servo.
"""

from __future__ import annotations

import math
import os
import tomllib
from functools import cache
from typing import NamedTuple

from palmpick.errors import ConfigError


class ServoModel(NamedTuple):
    """One servo model's data (immutable). A NamedTuple, not a frozen dataclass: the class is made at import
    without generating and compiling six methods, which every command's start-up would pay."""

    name: str
    model_number: int
    protocol: float
    resolution: int
    angle_span_deg: float
    centre_tick: int
    speed_unit_rpm: float
    max_speed_rpm: float
    factory_baud: int
    max_speed_value: int

    @property
    def deg_per_tick(self) -> float:
        # MX-28: 360/4096 = 0.088 deg; AX-12A: 300/1024 = 0.293 deg (e-manual "Goal Position")
        return self.angle_span_deg / self.resolution

    @property
    def max_speed_deg_s(self) -> float:
        return self.max_speed_rpm * 6.0  # 1 rpm = 360 deg / 60 s

    @property
    def angle_range_deg(self) -> tuple[float, float]:
        """Servo angles reachable by ticks 0 .. resolution-1, relative to the centre tick."""
        lo = -self.centre_tick * self.deg_per_tick
        hi = (self.resolution - 1 - self.centre_tick) * self.deg_per_tick
        return lo, hi

    def deg_to_ticks(self, servo_deg: float) -> int:
        """Servo angle (0 = centre tick) to a Goal Position value; out of range raises ValueError."""
        if not math.isfinite(servo_deg):
            raise ValueError(f"{self.name}: servo angle {servo_deg!r} is not finite")
        tick = self.centre_tick + round(servo_deg / self.deg_per_tick)
        if not 0 <= tick < self.resolution:
            raise ValueError(
                f"{self.name}: servo angle {servo_deg:.2f} deg is outside the servo's "
                f"{self.angle_range_deg[0]:.1f}..{self.angle_range_deg[1]:.1f} deg"
            )
        return tick

    def ticks_to_deg(self, tick: int) -> float:
        if not 0 <= tick < self.resolution:
            raise ValueError(f"{self.name}: tick {tick} outside 0..{self.resolution - 1}")
        return (tick - self.centre_tick) * self.deg_per_tick

    def speed_to_value(self, deg_s: float) -> int:
        """Moving Speed register value for a joint speed; 0 means 'no speed control' so never return it."""
        rpm = abs(deg_s) / 6.0
        value = max(1, round(rpm / self.speed_unit_rpm))
        return min(value, self.max_speed_value)

    def value_to_speed(self, value: int) -> float:
        return value * self.speed_unit_rpm * 6.0


@cache
def servo_models() -> dict[str, ServoModel]:
    with open(os.path.join(os.path.dirname(__file__), "servo_models.toml"), encoding="utf-8") as f:
        text = f.read()
    raw = tomllib.loads(text)
    return {name: ServoModel(name=name, **fields) for name, fields in raw.items()}


def servo_model(name: str, field: str = "servo") -> ServoModel:
    models = servo_models()
    if name not in models:
        raise ConfigError(field, f"unknown servo model {name!r} (known: {', '.join(sorted(models))})")
    return models[name]
