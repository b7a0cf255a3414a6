"""A recording's steering palm as arrays, and the filters run over it (for plots and the evaluation)."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from palmpick.hand.frame import HandFrame
from palmpick.hand.steering import steering_hand  # the loop's and replay's rule: plots show what steers
from palmpick.signal.base import SignalError
from palmpick.signal.chain import FilterChain, FilterConfig


def palm_series(frames: Iterable[HandFrame], prefer: str = "right") -> tuple[np.ndarray, np.ndarray]:
    """(t_us (N,), palm (N, 3) Leap mm with NaN rows for frames without a steering hand)."""
    ts, ps = [], []
    for f in frames:
        h, _rule = steering_hand(f, prefer)
        ts.append(f.timestamp_us)
        ps.append(h.palm_position if h is not None else (np.nan, np.nan, np.nan))
    return np.asarray(ts, dtype=np.int64), np.asarray(ps, dtype=float).reshape(-1, 3)


def filter_series(t_us: np.ndarray, palm: np.ndarray, cfg: FilterConfig | None = None) -> np.ndarray:
    """Run a fresh chain over a series; NaN rows (no hand) stay NaN and restart the chain."""
    chain = FilterChain(cfg)
    out = np.full_like(palm, np.nan)
    for i, (t, p) in enumerate(zip(t_us, palm, strict=True)):
        if not np.all(np.isfinite(p)):
            chain.reset()
            continue
        try:
            out[i] = chain.update(int(t), p)
        except SignalError:
            chain.reset()
    return out
