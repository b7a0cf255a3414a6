"""Protocol 1.0 control tables as data (control_tables.toml), one per servo model."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from functools import cache
from importlib import resources

from palmpick.errors import ConfigError


@dataclass(frozen=True)
class ControlItem:
    name: str
    address: int
    size: int
    writable: bool
    initial: int | None = None
    min: int | None = None
    max: int | None = None

    def check(self, value: int) -> int:
        if not self.writable:
            raise ValueError(f"{self.name} (addr {self.address}) is read-only")
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{self.name} must be an integer, got {value!r}")
        lo = 0 if self.min is None else self.min
        hi = (1 << (8 * self.size)) - 1 if self.max is None else self.max
        if not lo <= value <= hi:
            raise ValueError(f"{self.name} must be {lo}..{hi}, got {value}")
        return value


@cache
def control_tables() -> dict[str, dict[str, ControlItem]]:
    raw = tomllib.loads(
        resources.files("palmpick.robots.dynamixel").joinpath("control_tables.toml").read_text()
    )
    tables: dict[str, dict[str, ControlItem]] = {}
    for model, items in raw.items():
        tables[model] = {
            name: ControlItem(
                name=name,
                address=it["address"],
                size=it["size"],
                writable=it["access"] == "RW",
                initial=it.get("initial"),
                min=it.get("min"),
                max=it.get("max"),
            )
            for name, it in items.items()
        }
    return tables


def control_table(model: str) -> dict[str, ControlItem]:
    tables = control_tables()
    if model not in tables:
        raise ConfigError("servo", f"no control table for {model!r} (known: {', '.join(sorted(tables))})")
    return tables[model]


def model_by_number(number: int) -> str | None:
    for name, table in control_tables().items():
        if table["model_number"].initial == number:
            return name
    return None
