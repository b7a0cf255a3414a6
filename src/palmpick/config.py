"""One TOML file describes a robot. `load_config()` reads it and validates every section.

Each section belongs to the subpackage that uses it (arm -> palmpick.arm.model, ...); this module only
composes them, computes the config hash the firmware echoes, and names the field of every bad value.
"""

from __future__ import annotations

import hashlib
import json
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from palmpick.arm.model import ArmModel
from palmpick.board_config import BoardConfig
from palmpick.control.pick_config import PickSequence
from palmpick.control.safety_config import SafetyConfig
from palmpick.errors import ConfigError
from palmpick.hand.config import HandConfig
from palmpick.mapping import MappingConfig
from palmpick.remote.config import RemoteConfig
from palmpick.signal.chain import FilterConfig
from palmpick.signal.trigger import TriggerConfig

DEFAULT_CONFIG = "paper"


@dataclass(frozen=True)
class BusConfig:
    baud: int = 1_000_000
    return_delay_us: int = 0

    @classmethod
    def from_dict(cls, raw: dict[str, Any], field_name: str = "bus") -> BusConfig:
        baud = raw.get("baud", 1_000_000)
        # Protocol 1.0 Baud Rate register: bps = 2,000,000 / (value + 1), value 1..254
        if isinstance(baud, bool) or not isinstance(baud, int) or not 7_843 <= baud <= 1_000_000:
            raise ConfigError(f"{field_name}.baud", f"must be a Dynamixel 1.0 baud rate, got {baud!r}")
        delay = raw.get("return_delay_us", 0)
        if isinstance(delay, bool) or not isinstance(delay, int) or not 0 <= delay <= 508 or delay % 2:
            raise ConfigError(
                f"{field_name}.return_delay_us", f"must be 0..508 in steps of 2 us, got {delay!r}"
            )
        return cls(baud=baud, return_delay_us=delay)


@dataclass(frozen=True)
class RobotConfig:
    name: str
    arm: ArmModel
    bus: BusConfig = field(default_factory=BusConfig)
    pick: PickSequence = field(default_factory=PickSequence)  # control/pick_config.py
    safety: SafetyConfig = field(default_factory=SafetyConfig)  # control/safety_config.py
    mapping: MappingConfig = field(default_factory=MappingConfig)  # mapping.py
    filter: FilterConfig = field(default_factory=FilterConfig)  # signal/chain.py
    trigger: TriggerConfig = field(default_factory=TriggerConfig)  # signal/trigger.py
    remote: RemoteConfig = field(default_factory=RemoteConfig)  # remote/config.py
    hand: HandConfig = field(default_factory=HandConfig)  # hand/config.py
    board: BoardConfig = field(default_factory=BoardConfig)  # board_config.py
    raw: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)
    source: str = ""

    @classmethod
    def from_dict(cls, raw: dict[str, Any], source: str = "") -> RobotConfig:
        name = raw.get("name", "robot")
        if not isinstance(name, str):
            raise ConfigError("name", f"must be a string, got {name!r}")
        arm = ArmModel.from_dict(raw.get("arm"), "arm")
        pick = PickSequence.from_dict(raw.get("pick"), "pick")
        pick.check_against(arm, "pick")
        return cls(
            name=name,
            arm=arm,
            bus=BusConfig.from_dict(raw.get("bus", {}), "bus"),
            pick=pick,
            safety=SafetyConfig.from_dict(raw.get("safety"), "safety"),
            mapping=MappingConfig.from_dict(raw.get("mapping"), "mapping"),
            filter=FilterConfig.from_dict(raw.get("filter"), "filter"),
            trigger=TriggerConfig.from_dict(raw.get("trigger"), "trigger"),
            remote=RemoteConfig.from_dict(raw.get("remote"), "remote"),
            hand=HandConfig.from_dict(raw.get("hand"), "hand"),
            board=BoardConfig.from_dict(raw.get("board"), "board", source),
            raw=raw,
            source=source,
        )

    @property
    def hash(self) -> str:
        """sha256 of the canonical JSON of the file's contents: the firmware echoes its first 8 hex digits."""
        canon = json.dumps(self.raw, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(canon.encode()).hexdigest()


def load_config(path: str | Path | None = None) -> RobotConfig:
    """Load a robot TOML file; None loads the paper's arm shipped with palmpick."""
    if path is None:
        text = resources.files("palmpick.configs").joinpath(f"{DEFAULT_CONFIG}.toml").read_text()
        source = f"palmpick/configs/{DEFAULT_CONFIG}.toml"
    else:
        p = Path(path)
        if not p.is_file():
            raise ConfigError("config", f"no such file: {p}")
        text, source = p.read_text(), str(p)
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("config", f"{source}: not valid TOML: {exc}") from exc
    return RobotConfig.from_dict(raw, source)
