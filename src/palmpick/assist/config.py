"""The [assist] section of a robot config: the picking assist's mode and level.

    [assist]
    mode = "off"      # off (the paper's behaviour), snap, auto
    level = 0.5       # snap: the largest share of the target taken by the fruit (policy blending), 0-1

The operator changes both at run time in the interface's settings (control/loop.py SETTINGS "assist",
"assist_level"); the file's values are where a session starts.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from palmpick.control.assist_modes import ASSIST_MODES, AssistMode
from palmpick.errors import ConfigError
from palmpick.fields import number, reject_unknown, table


def assist_mode(value: object, field_name: str = "assist.mode") -> AssistMode:
    """`value` as an assist mode, or ConfigError naming the choices."""
    for m in ASSIST_MODES:
        if value == m:
            return m
    raise ConfigError(field_name, f"must be one of {ASSIST_MODES}, got {value!r}")


def assist_level(value: object, field_name: str = "assist.level") -> float:
    return number(value, field_name, lo=0.0, hi=1.0)


@dataclass(frozen=True)
class AssistConfig:
    mode: AssistMode = "off"
    level: float = 0.5

    @classmethod
    def from_dict(cls, raw: Any, field_name: str = "assist") -> AssistConfig:
        sec = table(raw, field_name)
        reject_unknown(sec, set(cls.__dataclass_fields__), field_name)
        kw: dict[str, Any] = {}
        if "mode" in sec:
            kw["mode"] = assist_mode(sec["mode"], f"{field_name}.mode")
        if "level" in sec:
            kw["level"] = assist_level(sec["level"], f"{field_name}.level")
        return cls(**kw)
