"""One TOML file describes a robot. `load_config()` reads it and validates every section.

Each section belongs to the subpackage that uses it (arm -> palmpick.arm.model, ...); this module only
composes them, computes the config hash the firmware echoes, and names the field of every bad value.
"""

from __future__ import annotations

import json
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from palmpick.arm.model import ArmModel
from palmpick.assist.config import AssistConfig
from palmpick.board_config import BoardConfig
from palmpick.control.pick_config import PickSequence
from palmpick.control.safety_config import SafetyConfig
from palmpick.errors import ConfigError
from palmpick.fields import is_integer, reject_unknown, table
from palmpick.hand.config import HandConfig
from palmpick.mapping_config import MappingConfig
from palmpick.perception.config import PerceptionConfig
from palmpick.remote.config import RemoteConfig
from palmpick.signal.filter_config import FilterConfig
from palmpick.signal.trigger_config import TriggerConfig

DEFAULT_CONFIG = "paper"


# The Baud Rate register's values that the MX-28 and AX-12A e-manuals list (Protocol 1.0, address 4,
# bps = 2,000,000 / (value + 1)): 1, 3, 4, 7, 9, 16, 34, 103, 207. Other register values are legal but
# off the nominal rate by up to 3 %, and no adapter or board in palmpick's docs uses them.
PROTOCOL1_BAUDS = (1_000_000, 500_000, 400_000, 250_000, 200_000, 115_200, 57_600, 19_200, 9_600)


@dataclass(frozen=True)
class BusConfig:
    baud: int = 1_000_000
    return_delay_us: int = 0

    @classmethod
    def from_dict(cls, raw: Mapping[str, Any] | None, field_name: str = "bus") -> BusConfig:
        sec = table(raw, field_name)
        reject_unknown(sec, set(cls.__dataclass_fields__), field_name)
        baud = sec.get("baud", 1_000_000)
        if not is_integer(baud) or baud not in PROTOCOL1_BAUDS:
            raise ConfigError(
                f"{field_name}.baud",
                f"must be a Protocol 1.0 baud rate ({', '.join(map(str, PROTOCOL1_BAUDS))}), got {baud!r}",
            )
        delay = sec.get("return_delay_us", 0)
        # Return Delay Time (address 5): 2 us per unit, 0..254
        if isinstance(delay, bool) or not isinstance(delay, int) or not 0 <= delay <= 508 or delay % 2:
            raise ConfigError(
                f"{field_name}.return_delay_us", f"must be 0..508 in steps of 2 us, got {delay!r}"
            )
        return cls(baud=int(baud), return_delay_us=delay)


@dataclass(frozen=True)
class RobotConfig:
    name: str
    arm: ArmModel
    bus: BusConfig = field(default_factory=BusConfig)
    pick: PickSequence = field(default_factory=PickSequence)  # control/pick_config.py
    safety: SafetyConfig = field(default_factory=SafetyConfig)  # control/safety_config.py
    mapping: MappingConfig = field(default_factory=MappingConfig)  # mapping.py
    filter: FilterConfig = field(default_factory=FilterConfig)  # signal/filter_config.py
    trigger: TriggerConfig = field(default_factory=TriggerConfig)  # signal/trigger.py
    remote: RemoteConfig = field(default_factory=RemoteConfig)  # remote/config.py
    hand: HandConfig = field(default_factory=HandConfig)  # hand/config.py
    board: BoardConfig = field(default_factory=BoardConfig)  # board_config.py
    perception: PerceptionConfig = field(default_factory=PerceptionConfig)  # perception/config.py
    assist: AssistConfig = field(default_factory=AssistConfig)  # assist/config.py
    raw: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)
    source: str = ""

    @classmethod
    def sections(cls) -> set[str]:
        """The top-level keys a robot file may hold: `name` and one table per section field above. A new
        section registers by adding its field here and its from_dict call below (whose own keys it checks
        with palmpick.fields.reject_unknown); this check then knows it."""
        return {f.name for f in fields(cls)} - {"raw", "source"}

    @classmethod
    def from_dict(cls, raw: dict[str, Any], source: str = "") -> RobotConfig:
        reject_unknown(raw, cls.sections(), "robot config (top level)")
        # The keep-out boxes keep the arm out of its pedestal and the basket: a file cut short (or a section
        # left out) must not run without them unnoticed. No boxes at all is said on purpose: keepout = [].
        safety = raw.get("safety")
        if safety is None:
            raise ConfigError(
                "safety",
                "missing: the keep-out boxes (pedestal, basket) live in [safety]; is the file cut short? "
                "Write [safety] with keepout = [] to run without any on purpose",
            )
        safety_config = SafetyConfig.from_dict(safety, "safety")  # its own keys checked first
        if "keepout" not in safety:
            raise ConfigError(
                "safety.keepout",
                "missing: list the keep-out boxes ([[safety.keepout]]), or write keepout = [] to run "
                "without any on purpose",
            )
        name = raw.get("name", "robot")
        if not isinstance(name, str):
            raise ConfigError("name", f"must be a string, got {name!r}")
        arm = ArmModel.from_dict(raw.get("arm"), "arm")
        pick = PickSequence.from_dict(raw.get("pick"), "pick")
        pick.check_against(arm, "pick")
        return cls(
            name=name,
            arm=arm,
            bus=BusConfig.from_dict(raw.get("bus"), "bus"),
            pick=pick,
            safety=safety_config,
            mapping=MappingConfig.from_dict(raw.get("mapping"), "mapping"),
            filter=FilterConfig.from_dict(raw.get("filter"), "filter"),
            trigger=TriggerConfig.from_dict(raw.get("trigger"), "trigger"),
            remote=RemoteConfig.from_dict(raw.get("remote"), "remote"),
            hand=HandConfig.from_dict(raw.get("hand"), "hand"),
            board=BoardConfig.from_dict(raw.get("board"), "board", source),
            perception=PerceptionConfig.from_dict(raw.get("perception"), "perception"),
            assist=AssistConfig.from_dict(raw.get("assist"), "assist"),
            raw=raw,
            source=source,
        )

    @property
    def hash(self) -> str:
        """sha256 of the canonical JSON of the file's contents: the firmware echoes its first 8 hex digits."""
        import hashlib  # here: a command that never asks the hash does not load OpenSSL (startup)

        canon = json.dumps(self.raw, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(canon.encode()).hexdigest()


def load_config(path: str | os.PathLike[str] | None = None) -> RobotConfig:
    """Load a robot TOML file; None loads the paper's arm shipped with palmpick."""
    # os.path, not pathlib: reading a config is every command's start-up, and pathlib's import is not free
    if path is None:
        name = os.path.join(os.path.dirname(__file__), "configs", f"{DEFAULT_CONFIG}.toml")
        with open(name, encoding="utf-8") as f:
            text = f.read()
        source = f"palmpick/configs/{DEFAULT_CONFIG}.toml"
    else:
        p = os.fspath(path)
        if not os.path.isfile(p):
            raise ConfigError(
                "config", f"no such file: {p}" if not os.path.exists(p) else f"{p} is not a file"
            )
        try:
            with open(p, encoding="utf-8") as f:
                text, source = f.read(), p
        except UnicodeDecodeError:
            raise ConfigError("config", f"{p}: not a text file (TOML is UTF-8)") from None
        except OSError as exc:
            raise ConfigError("config", f"{p}: {exc.strerror}") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("config", f"{source}: not valid TOML: {exc}") from exc
    try:
        return RobotConfig.from_dict(raw, source)
    except ConfigError as exc:
        raise exc.in_file(source) from None  # the one line names the file, the section and the key
