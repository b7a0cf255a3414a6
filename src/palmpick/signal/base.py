"""What every filter stage shares: the sample check and the Stage protocol.

A stage consumes a stream of (timestamp_us, xyz in Leap mm) and returns one xyz per sample. Bad input (NaN,
a timestamp that does not advance) raises SignalError and leaves the stage exactly as it was.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from palmpick.errors import PalmpickError


class SignalError(PalmpickError, ValueError):
    """A sample a filter cannot take: not finite, wrong shape, or not later than the previous one."""


def check_sample(t_us: int, xyz: object, last_t_us: int | None) -> np.ndarray:
    """Validate one sample; return it as a float64 array (3,). Never mutates any state."""
    if isinstance(t_us, bool) or not isinstance(t_us, int | np.integer):
        raise SignalError(f"timestamp must be an integer number of microseconds, got {t_us!r}")
    try:
        x = np.asarray(xyz, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise SignalError(f"position must be 3 numbers, got {xyz!r}") from exc
    if x.shape != (3,):
        raise SignalError(f"position must be 3 numbers, got {x.shape[0]}")
    if not (math.isfinite(x[0]) and math.isfinite(x[1]) and math.isfinite(x[2])):
        raise SignalError(f"position must be finite, got {x.tolist()}")
    if last_t_us is not None and t_us <= last_t_us:
        raise SignalError(f"timestamp {t_us} us does not advance past {last_t_us} us")
    return x


class Stage(Protocol):
    """One filter stage. `update` returns the stage's output for this sample (Leap mm)."""

    def update(self, t_us: int, xyz: np.ndarray) -> np.ndarray: ...

    def reset(self) -> None: ...
