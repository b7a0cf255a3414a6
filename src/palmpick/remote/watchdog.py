"""The robot's hold-on-silence watchdog (docs/remote.md, "Safety on the robot's side").

If no fresh hand message arrives for `timeout_s`, the robot holds and says why; it stays held (latched)
until the operator re-engages explicitly, so a link that flickers back cannot restart motion on its own.
The robot station checks it every `tick_s`, so the arm holds at most timeout_s + tick_s after the last
message (default 100 + 10 ms, inside the 150 ms bound of docs/remote.md), plus however late the OS runs that tick (the
station reports it with the hold as `tick_late_ms`).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class HoldWatchdog:
    timeout_s: float
    last_feed_s: float | None = None
    tripped: bool = False
    tripped_at_s: float | None = None
    trips: int = 0

    def __post_init__(self) -> None:
        if not self.timeout_s > 0:
            raise ValueError(f"watchdog timeout must be > 0 s, got {self.timeout_s!r}")

    def arm(self, now_s: float) -> None:
        """Start watching from now."""
        self.last_feed_s = now_s
        self.tripped = False
        self.tripped_at_s = None

    def disarm(self) -> None:
        """Nobody is streaming yet (no lease, or engaged but no frame yet): nothing to watch."""
        self.last_feed_s = None
        self.tripped = False

    @property
    def armed(self) -> bool:
        return self.last_feed_s is not None

    def feed(self, now_s: float) -> bool:
        """A fresh hand message came. Returns True if it may be acted on (not while tripped).

        The first message after `disarm` arms the watchdog: an operator who engages and then takes a while
        to start streaming is not "silent" (the arm holds anyway until the first frame comes).
        """
        if self.tripped:
            return False
        self.last_feed_s = now_s
        return True

    def check(self, now_s: float) -> float | None:
        """The silence in seconds when the watchdog trips now (once), else None."""
        if self.last_feed_s is None or self.tripped:
            return None
        silent = now_s - self.last_feed_s
        if silent >= self.timeout_s - 1e-9:  # float sums of tick periods land a hair short
            self.tripped = True
            self.tripped_at_s = now_s
            self.trips += 1
            return silent
        return None
