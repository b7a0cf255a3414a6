"""The filter chain of the palm position, built from the robot config's [filter] section.

Default: spike rejection -> One Euro -> the paper's dead zone. The One Euro stage removes the jitter with a
cutoff that opens as soon as the palm moves (little lag); the dead zone then holds the last few tenths of a
millimetre of residual jitter at rest to exactly zero motion (paper 2.7: the arm must stand still). The paper's
own chain (dead zone + centred LWLR) is `stages = ["deadzone", "lwlr"]`.

A gap longer than `max_gap_s` between samples (the hand was lost) restarts every stage: the filter never
smooths across a gap from a stale position.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from palmpick.errors import ConfigError
from palmpick.fields import boolean, choice, integer, number, reject_unknown, table, vector
from palmpick.signal.base import Stage, check_sample
from palmpick.signal.deadzone import PAPER_WIDTHS_MM, DeadZone
from palmpick.signal.lwlr import LWLR
from palmpick.signal.one_euro import OneEuro
from palmpick.signal.outliers import SpikeRejector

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


def build_stage(name: str, cfg: FilterConfig) -> Stage:
    if name == "spikes":
        s = cfg.spikes
        return SpikeRejector(s.max_jump_mm, s.max_accel_mm_s2, s.max_hold)
    if name == "one_euro":
        o = cfg.one_euro
        return OneEuro(o.min_cutoff_hz, o.beta, o.d_cutoff_hz)
    if name == "deadzone":
        return DeadZone(cfg.deadzone.widths_mm)
    if name == "lwlr":
        lw = cfg.lwlr
        return LWLR(lw.window, lw.tau_s, lw.centred)
    raise ConfigError("filter.stages", f"unknown stage {name!r}")


class FilterChain:
    """The configured stages in order; per sample, (timestamp_us, palm xyz mm) -> filtered xyz mm."""

    def __init__(self, cfg: FilterConfig | None = None):
        self.cfg = cfg or FilterConfig()
        self.stages: list[Stage] = [build_stage(n, self.cfg) for n in self.cfg.stages]
        self._max_gap_us = int(self.cfg.max_gap_s * 1e6)
        self._last_t: int | None = None

    @property
    def delay_frames(self) -> int:
        return sum(getattr(s, "delay_frames", 0) for s in self.stages)

    def reset(self) -> None:
        for s in self.stages:
            s.reset()
        self._last_t = None

    def update(self, t_us: int, xyz: ArrayLike) -> np.ndarray:
        x = check_sample(t_us, xyz, self._last_t)  # validated before any stage changes
        if self._last_t is not None and int(t_us) - self._last_t > self._max_gap_us:
            self.reset()
        self._last_t = int(t_us)
        for s in self.stages:
            x = s.update(t_us, x)
        return x

    def run(self, t_us: Sequence[int] | np.ndarray, xyz: np.ndarray) -> np.ndarray:
        """Filter a whole recording (N,) timestamps and (N, 3) positions; returns (N, 3)."""
        return np.stack([self.update(int(t), p) for t, p in zip(t_us, xyz, strict=True)])


def config_section(raw: Mapping[str, Any] | None) -> FilterConfig:
    return FilterConfig.from_dict(raw, "filter")
