"""The filter chain of the palm position, built from the robot config's [filter] section.

Default: spike rejection -> One Euro -> the paper's dead zone. The One Euro stage removes the jitter with a
cutoff that opens as soon as the palm moves (little lag); the dead zone then holds the last few tenths of a
millimetre of residual jitter at rest to exactly zero motion (paper 2.7: the arm must stand still). The paper's
own chain (dead zone + centred LWLR) is `stages = ["deadzone", "lwlr"]`.

A gap longer than `max_gap_s` between samples (the hand was lost) restarts every stage: the filter never
smooths across a gap from a stale position.

The section's dataclasses (FilterConfig and one per stage) live in filter_config.py and are named here too.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from palmpick.errors import ConfigError
from palmpick.signal.base import Stage, check_sample
from palmpick.signal.deadzone import DeadZone
from palmpick.signal.filter_config import (  # the [filter] section, apart so that reading a config loads no stage
    STAGE_NAMES,
    DeadZoneConfig,
    FilterConfig,
    LWLRConfig,
    OneEuroConfig,
    SpikesConfig,
    config_section,
)
from palmpick.signal.lwlr import LWLR
from palmpick.signal.one_euro import OneEuro
from palmpick.signal.outliers import SpikeRejector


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


__all__ = [
    "STAGE_NAMES",
    "DeadZoneConfig",
    "FilterChain",
    "FilterConfig",
    "LWLRConfig",
    "OneEuroConfig",
    "SpikesConfig",
    "build_stage",
    "config_section",
]
