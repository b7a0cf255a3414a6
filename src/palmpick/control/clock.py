"""The loop's clock: simulated time for the simulator (runs faster than real time), the wall for real arms."""

from __future__ import annotations

import time
from typing import Protocol


class Clock(Protocol):
    def now_s(self) -> float: ...


class WallClock:
    """Host monotonic time: real robots move in real time."""

    def now_s(self) -> float:
        return time.monotonic()


class SimClock:
    """Simulated seconds, advanced only by the simulator (robots/sim) as it steps the physics."""

    def __init__(self, start_s: float = 0.0) -> None:
        self._t = float(start_s)

    def now_s(self) -> float:
        return self._t

    def advance_to(self, t_s: float) -> None:
        if t_s < self._t:
            raise ValueError(f"simulated time cannot go back ({t_s} < {self._t})")
        self._t = float(t_s)
