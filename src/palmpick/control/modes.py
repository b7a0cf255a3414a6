"""The manipulator's modes (paper 2.8.2) and which changes between them are allowed.

zero: every servo at its zero, the arm straight up (communication test, standby rest).
ready: picking ready, collaborative control on: the arm goes to the pose of the interaction box's centre,
       then follows the hand. The collaborative switch ("Switch On", Fig. 11) turns following on and off.
drop: fruit dropping: the pick sequence runs (cut, twist, carry to the basket, open, return).
stopped: after an emergency stop; only an explicit change to zero or ready leaves it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

MODES = ("zero", "ready", "drop", "stopped")

# from -> the modes it may change to. drop ends by itself (pick done -> ready) or by a stop.
ALLOWED = {
    "zero": {"ready", "stopped"},
    "ready": {"zero", "drop", "stopped"},
    "drop": {"ready", "stopped"},
    "stopped": {"zero", "ready"},
}


class ModeError(ValueError):
    pass


@dataclass
class ModeMachine:
    mode: str = "zero"
    collaborative: bool = False
    history: list[tuple[str, str, str]] = field(default_factory=list)  # (from, to, why)

    def change(self, to: str, why: str = "") -> bool:
        """Change mode; returns False when already there, raises ModeError when not allowed."""
        if to not in MODES:
            raise ModeError(f"unknown mode {to!r} (known: {', '.join(MODES)})")
        if to == self.mode:
            return False
        if to not in ALLOWED[self.mode]:
            raise ModeError(f"cannot change from {self.mode} to {to}")
        self.history.append((self.mode, to, why))
        self.mode = to
        if to in ("zero", "stopped"):
            self.collaborative = False
        return True
