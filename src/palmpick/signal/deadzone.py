"""The paper's static dead zone (2.7, Table 3).

The paper measured the still palm's fluctuation at six places: on average 2.0 mm (X) x 1.4 mm (Z) x 1.9 mm (Y)
(Table 3; its printed averages do not follow from its rows, see docs/paper-notes.md) and ignores palm motion within that
range. Here: the output holds at an anchor until the input leaves an axis-aligned box of half those widths
around it; then the output takes the input and the box re-anchors there. At rest this gives exactly zero motion;
during a move it costs at most one half-width of position (a lag of half-width / speed).
"""

from __future__ import annotations

import numpy as np

from palmpick.signal.base import check_sample
from palmpick.signal.filter_config import PAPER_WIDTHS_MM  # Table 3's averages, with the section's defaults


class DeadZone:
    def __init__(self, widths_mm: tuple[float, float, float] = PAPER_WIDTHS_MM):
        w = np.asarray(widths_mm, dtype=float)
        if w.shape != (3,) or not np.all(np.isfinite(w)) or np.any(w < 0):
            raise ValueError(f"dead zone widths must be 3 numbers >= 0 mm, got {widths_mm!r}")
        self.half = w / 2.0
        self.reset()

    def reset(self) -> None:
        self._anchor: np.ndarray | None = None
        self._last_t: int | None = None

    def update(self, t_us: int, xyz: np.ndarray) -> np.ndarray:
        x = check_sample(t_us, xyz, self._last_t)
        self._last_t = int(t_us)
        if self._anchor is None or np.any(np.abs(x - self._anchor) > self.half):
            self._anchor = x
        return self._anchor.copy()
