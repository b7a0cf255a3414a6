"""The [trigger] section: which gesture picks, the rest after a pick, the pinch / grab thresholds, and the
taps' own [trigger.tap] (trigger.py has the trigger itself).

Apart from the trigger so that reading a robot config does not build the detector's classes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from palmpick.errors import ConfigError
from palmpick.fields import choice, number, reject_unknown, table
from palmpick.signal.tap_config import TapConfig

GESTURES = ("double_tap", "pinch", "grab")


@dataclass(frozen=True)
class TriggerConfig:
    gesture: str = "double_tap"
    refractory_s: float = 1.0
    strength_on: float = 0.8
    strength_off: float = 0.5
    hold_s: float = 0.15
    tap: TapConfig = field(default_factory=TapConfig)

    def __post_init__(self) -> None:
        choice(self.gesture, "trigger.gesture", GESTURES)
        number(self.refractory_s, "trigger.refractory_s", lo=0.0, hi=60.0)
        number(self.strength_on, "trigger.strength_on", lo=0.0, lo_open=True, hi=1.0)
        number(self.strength_off, "trigger.strength_off", lo=0.0, hi=1.0)
        if self.strength_off >= self.strength_on:
            raise ConfigError("trigger.strength_off", f"must be below strength_on {self.strength_on}")
        number(self.hold_s, "trigger.hold_s", lo=0.0, hi=5.0)

    @classmethod
    def from_dict(cls, raw: object, field_name: str = "trigger") -> TriggerConfig:
        raw = table(raw, field_name)
        reject_unknown(raw, set(cls.__dataclass_fields__), field_name)
        kwargs = {k: v for k, v in raw.items() if k != "tap"}
        return cls(**kwargs, tap=TapConfig.from_dict(raw.get("tap"), f"{field_name}.tap"))
