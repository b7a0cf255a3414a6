"""The manipulator's modes (paper 2.8.2) and which changes between them are allowed.

zero: every servo at its zero, the arm straight up (communication test, standby rest).
ready: picking ready, collaborative control on: the arm goes to the pose of the interaction box's centre,
       then follows the hand. The collaborative switch ("Switch On", Fig. 11) turns following on and off.
drop: fruit dropping: the pick sequence runs (cut, twist, carry to the basket, open, return).
stopped: the latched stop (an emergency stop, a robot that reports its own stop latched, a robot just
       connected or lost): no mode request leaves it; only the operator's explicit Reset does, to idle.
       The latch keeps its cause. (IEC 60204-1 9.2.5.3: the reset is a separate act and starts nothing.)
idle: after a Reset: the stop released, no mode chosen, collaborative control off, the arm held where it
      is; the operator then picks zero or ready.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum


class Mode(StrEnum):
    """The modes; each member is the string the interfaces, the recordings and the remote protocol carry."""

    ZERO = "zero"
    READY = "ready"
    DROP = "drop"
    STOPPED = "stopped"
    IDLE = "idle"


MODES: tuple[str, ...] = tuple(m.value for m in Mode)

# from -> the modes it may change to. drop ends by itself (pick done -> ready) or by a stop.
ALLOWED: dict[Mode, frozenset[Mode]] = {
    Mode.ZERO: frozenset({Mode.READY, Mode.STOPPED}),
    Mode.READY: frozenset({Mode.ZERO, Mode.DROP, Mode.STOPPED}),
    Mode.DROP: frozenset({Mode.READY, Mode.STOPPED}),
    Mode.STOPPED: frozenset({Mode.IDLE}),  # only by reset(): see ModeMachine.reset
    Mode.IDLE: frozenset({Mode.ZERO, Mode.READY, Mode.STOPPED}),
}
RESET_ONLY = Mode.IDLE  # the one way out of stopped, taken by ModeMachine.reset and nothing else
# collaborative control is off in these (it is on only where the arm may follow the hand)
NOT_COLLABORATIVE = frozenset({Mode.ZERO, Mode.STOPPED, Mode.IDLE})
HOLDING = frozenset({Mode.STOPPED, Mode.IDLE})  # the arm holds: nothing is sent, nothing parks


class ModeError(ValueError):
    pass


class StopLatched(ModeError):
    """A mode request while the stop is latched: refused, with the stop's cause; Reset first."""

    def __init__(self, requested: str, cause: str | None):
        self.requested, self.cause = requested, cause
        super().__init__(
            f"the stop is latched ({cause or 'stopped'}): {requested} is refused until the operator's Reset"
        )


@dataclass
class ModeMachine:
    mode: Mode = Mode.ZERO
    collaborative: bool = False
    history: list[tuple[str, str, str]] = field(default_factory=list)  # (from, to, why)
    stop_cause: str | None = None  # while stopped: why (the latest stop act or report)

    def change(self, to: Mode | str, why: str = "") -> bool:
        """Change mode; returns False when already there, raises ModeError when not allowed (StopLatched
        for any request while stopped: only reset() leaves it). Entering stopped records why as its cause."""
        if to not in MODES:
            raise ModeError(f"unknown mode {to!r} (known: {', '.join(MODES)})")
        to = Mode(to)
        if self.mode == Mode.STOPPED and to != Mode.STOPPED:
            raise StopLatched(to, self.stop_cause)
        if to == Mode.STOPPED:
            self.stop_cause = why or "stopped"  # a new stop act while stopped updates the cause
        if to == self.mode:
            return False
        if to not in ALLOWED[self.mode]:
            raise ModeError(f"cannot change from {self.mode} to {to}")
        self._enter(to, why)
        return True

    def reset(self, why: str = "operator reset") -> str | None:
        """The operator's Reset: stopped -> idle, collaborative off; returns the cause it cleared (None
        when not stopped: nothing changes)."""
        if self.mode != Mode.STOPPED:
            return None
        cause, self.stop_cause = self.stop_cause, None
        self._enter(RESET_ONLY, why)
        return cause

    def _enter(self, to: Mode, why: str) -> None:
        self.history.append((self.mode, to, why))
        self.mode = to
        if to in NOT_COLLABORATIVE:
            self.collaborative = False
