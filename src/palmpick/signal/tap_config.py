"""The [trigger.tap] section: the tap detector's thresholds (taps.py has the detector and why each is what
it is; docs/hand-input.md the measurements behind them).

Apart from the detector so that reading a robot config (every command does, `palmpick ik` at start-up)
does not build the detector's classes.
"""

from __future__ import annotations

from dataclasses import dataclass

from palmpick.errors import ConfigError
from palmpick.fields import integer, number, reject_unknown, table


@dataclass(frozen=True)
class TapConfig:
    min_depth_mm: float = 8.0
    max_depth_mm: float = 70.0
    min_down_speed_mm_s: float = 80.0
    max_down_s: float = 0.30
    max_up_s: float = 0.25
    min_return_mm: float = 4.0
    return_frac: float = 0.15
    max_palm_speed_mm_s: float = 150.0
    speed_span_s: float = 0.06
    group_s: float = 0.25
    window_s: float = 0.40
    min_gap_s: float = 0.08
    # the detector's own outlier stage: a palm within 8 mm of its constant-velocity prediction plus
    # 0.5 a dt^2 at 1 g is a hand's palm (as in the filter's spike stage). 1 g, not 3 g: a reach's peak is
    # ~5.8 A / T^2, 5.4 m/s^2 for 150 mm in 0.4 s, and at 3 g a frame the tracker dropped (36 ms) lets a 20 mm jump through (19 mm of
    # allowance) and its velocity then rejects the good frames after it. In ../shared/data/leap 1 g rejects
    # no more than 3 frames of any recording beyond the glitches 3 g rejects (docs/hand-input.md).
    outlier_jump_mm: float = 8.0
    outlier_accel_mm_s2: float = 10_000.0
    outlier_max_hold: int = 3
    tip_spike_mm: float = 5.0
    # the clip and its wait look at three samples no further apart than this each: a one-frame spike at
    # >= 54 fps, even next to a dropped frame (37 ms); across a longer loss the neighbours say nothing
    tip_spike_gap_s: float = 0.04
    palm_gate_median: int = 5  # odd; 1 = the plain maximum
    level_span_s: float = 0.02  # a tap's depth between medians over this span (see _finger_tap)
    # the deeper stroke of a double tap at most this many times the shallower, below the lower rest
    max_depth_ratio: float = 3.0

    def __post_init__(self) -> None:
        f = "trigger.tap."
        number(self.min_depth_mm, f + "min_depth_mm", lo=0.0, lo_open=True)
        number(self.max_depth_mm, f + "max_depth_mm", lo=self.min_depth_mm, lo_open=True)
        number(self.min_down_speed_mm_s, f + "min_down_speed_mm_s", lo=0.0)
        number(self.max_down_s, f + "max_down_s", lo=0.0, lo_open=True, hi=2.0)
        number(self.max_up_s, f + "max_up_s", lo=0.0, lo_open=True, hi=2.0)
        number(self.min_return_mm, f + "min_return_mm", lo=0.0, lo_open=True)
        number(self.return_frac, f + "return_frac", lo=0.0, hi=1.0)
        number(self.max_palm_speed_mm_s, f + "max_palm_speed_mm_s", lo=0.0, lo_open=True)
        number(self.speed_span_s, f + "speed_span_s", lo=0.0, lo_open=True, hi=0.5)
        number(self.group_s, f + "group_s", lo=0.0, hi=1.0)
        number(self.window_s, f + "window_s", lo=0.0, lo_open=True, hi=2.0)
        number(self.min_gap_s, f + "min_gap_s", lo=0.0)
        number(self.outlier_jump_mm, f + "outlier_jump_mm", lo=0.0, lo_open=True)
        number(self.outlier_accel_mm_s2, f + "outlier_accel_mm_s2", lo=0.0)
        integer(self.outlier_max_hold, f + "outlier_max_hold", lo=0, hi=100)
        number(self.tip_spike_mm, f + "tip_spike_mm", lo=0.0, lo_open=True)
        number(self.tip_spike_gap_s, f + "tip_spike_gap_s", lo=0.0, lo_open=True, hi=1.0)
        integer(self.palm_gate_median, f + "palm_gate_median", lo=1, hi=21)
        number(self.level_span_s, f + "level_span_s", lo=0.0, hi=0.1)
        number(self.max_depth_ratio, f + "max_depth_ratio", lo=1.0)
        if self.palm_gate_median % 2 == 0:
            raise ConfigError(f + "palm_gate_median", f"must be odd, got {self.palm_gate_median}")
        if self.min_gap_s >= self.window_s:
            raise ConfigError(
                f + "min_gap_s", f"must be below window_s {self.window_s}, got {self.min_gap_s}"
            )

    @classmethod
    def from_dict(cls, raw: object, field_name: str = "trigger.tap") -> TapConfig:
        raw = table(raw, field_name)
        reject_unknown(raw, set(cls.__dataclass_fields__), field_name)
        return cls(**raw)
