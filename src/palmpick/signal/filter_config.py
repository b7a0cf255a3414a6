"""The [filter] section: which stages filter the palm position and their settings (chain.py has the chain
and why each stage is where it is; each stage's module the reasoning behind its defaults).

Apart from the stages so that reading a robot config (every command does, `palmpick ik` at start-up) does
not import them, nor numpy.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from palmpick.errors import ConfigError
from palmpick.fields import boolean, choice, integer, number, reject_unknown, table, vector

# Table 3 averages as full widths in Leap axes (x, y, z): X 2.0, Y 1.9, Z 1.4 mm (the dead zone, deadzone.py).
PAPER_WIDTHS_MM = (2.0, 1.9, 1.4)

STAGE_NAMES = ("spikes", "one_euro", "deadzone", "lwlr")


@dataclass(frozen=True)
class SpikesConfig:
    # outliers.py: 8 mm is five times a sample's spread about its prediction at the paper's noise; 1 g bounds
    # a hand's acceleration (a reach peaks at ~5.4 m/s^2), as the tap detector's own stage; a departure that
    # lasts longer than two frames is a real displacement and passes two frames late. 3 g let a 10-15 mm jump
    # through after a dropped frame at 60-90 fps (12 mm of allowance, 24 after a drop).
    max_jump_mm: float = 8.0
    max_accel_mm_s2: float = 10_000.0
    max_hold: int = 2

    def __post_init__(self) -> None:
        number(self.max_jump_mm, "filter.spikes.max_jump_mm", lo=0.0, lo_open=True)
        number(self.max_accel_mm_s2, "filter.spikes.max_accel_mm_s2", lo=0.0)
        integer(self.max_hold, "filter.spikes.max_hold", lo=0, hi=100)


@dataclass(frozen=True)
class OneEuroConfig:
    # bench/tune_signal.py's choice of 48 candidates (min cutoff x beta x derivative cutoff), tuned on
    # reach_path() seeds 100-104 with the tracker's artifacts at the worst of 60/90/115/200 fps (bench signal
    # scores seeds 0-4). Casiez's defaults are 1 Hz, beta 0, d_cutoff 1 Hz: a still hand needs the low cutoff
    # (0.2 Hz), a reach the cutoff opened by beta 0.08 s/mm (~10 ms of lag at 60 fps, ~135 ms at beta 0).
    min_cutoff_hz: float = 0.2
    beta: float = 0.08
    d_cutoff_hz: float = 1.0

    def __post_init__(self) -> None:
        number(self.min_cutoff_hz, "filter.one_euro.min_cutoff_hz", lo=0.0, lo_open=True)
        number(self.beta, "filter.one_euro.beta", lo=0.0)
        number(self.d_cutoff_hz, "filter.one_euro.d_cutoff_hz", lo=0.0, lo_open=True)


@dataclass(frozen=True)
class DeadZoneConfig:
    widths_mm: tuple[float, float, float] = PAPER_WIDTHS_MM

    def __post_init__(self) -> None:
        w = vector(self.widths_mm, "filter.deadzone.widths_mm")
        if any(v < 0 for v in w):
            raise ConfigError("filter.deadzone.widths_mm", f"widths must be >= 0 mm, got {list(w)}")


@dataclass(frozen=True)
class LWLRConfig:
    window: int = 11
    tau_s: float = 0.03
    centred: bool = True

    def __post_init__(self) -> None:
        integer(self.window, "filter.lwlr.window", lo=3, hi=1001)
        number(self.tau_s, "filter.lwlr.tau_s", lo=0.0, lo_open=True)
        boolean(self.centred, "filter.lwlr.centred")
        if self.centred and self.window % 2 == 0:
            raise ConfigError("filter.lwlr.window", f"a centred window must be odd, got {self.window}")


_SUB: dict[str, type[Any]] = {
    "spikes": SpikesConfig,
    "one_euro": OneEuroConfig,
    "deadzone": DeadZoneConfig,
    "lwlr": LWLRConfig,
}


@dataclass(frozen=True)
class FilterConfig:
    stages: tuple[str, ...] = ("spikes", "one_euro", "deadzone")
    max_gap_s: float = 0.25
    spikes: SpikesConfig = field(default_factory=SpikesConfig)
    one_euro: OneEuroConfig = field(default_factory=OneEuroConfig)
    deadzone: DeadZoneConfig = field(default_factory=DeadZoneConfig)
    lwlr: LWLRConfig = field(default_factory=LWLRConfig)

    def __post_init__(self) -> None:
        if isinstance(self.stages, str) or not isinstance(self.stages, Sequence):
            raise ConfigError("filter.stages", f"must be a list of stage names, got {self.stages!r}")
        for i, s in enumerate(self.stages):
            choice(s, f"filter.stages[{i}]", STAGE_NAMES)
        if len(set(self.stages)) != len(self.stages):
            raise ConfigError("filter.stages", f"a stage appears twice: {list(self.stages)}")
        number(self.max_gap_s, "filter.max_gap_s", lo=0.0, lo_open=True)

    @classmethod
    def from_dict(cls, raw: object, field_name: str = "filter") -> FilterConfig:
        raw = table(raw, field_name)
        reject_unknown(raw, {"stages", "max_gap_s", *_SUB}, field_name)
        kwargs: dict[str, Any] = {}
        if "stages" in raw:
            stages = raw["stages"]
            if not isinstance(stages, list):
                raise ConfigError(f"{field_name}.stages", f"must be a list of stage names, got {stages!r}")
            kwargs["stages"] = tuple(stages)
        if "max_gap_s" in raw:
            kwargs["max_gap_s"] = raw["max_gap_s"]
        for name, sub_cls in _SUB.items():
            sub = table(raw.get(name), f"{field_name}.{name}")
            known = set(sub_cls.__dataclass_fields__)
            reject_unknown(sub, known, f"{field_name}.{name}")
            sub_kwargs = dict(sub)
            if name == "deadzone" and "widths_mm" in sub_kwargs:
                sub_kwargs["widths_mm"] = vector(sub_kwargs["widths_mm"], f"{field_name}.deadzone.widths_mm")
            kwargs[name] = sub_cls(**sub_kwargs)
        return cls(**kwargs)

    def with_stages(self, *stages: str) -> FilterConfig:
        return FilterConfig(
            stages=tuple(stages),
            max_gap_s=self.max_gap_s,
            spikes=self.spikes,
            one_euro=self.one_euro,
            deadzone=self.deadzone,
            lwlr=self.lwlr,
        )


def config_section(raw: Mapping[str, Any] | None) -> FilterConfig:
    return FilterConfig.from_dict(raw, "filter")
