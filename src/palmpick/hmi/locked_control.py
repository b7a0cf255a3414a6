"""The interface's hold on a running loop: every LoopControl call made under the lock the loop's runner
holds while a frame runs, so that a page's request never lands in the middle of a frame (hmi/live.py's runner,
hmi/server.py's serve_loop)."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from palmpick.control.loop import ControlLoop
    from palmpick.control.payloads import Payload
from palmpick.errors import PalmpickError


class LockedControl:
    """LoopControl of `loop`, each call under `lock` (the runner holds it while a frame runs).

    `connected` (when given) says whether a robot is attached: with none, a request that would move an arm
    is refused with the reason, and the emergency stop has nothing to stop."""

    def __init__(
        self, loop: ControlLoop, lock: threading.RLock, connected: Callable[[], bool] | None = None
    ) -> None:
        self._loop, self._lock = loop, lock
        self._connected = connected or (lambda: True)

    def _needs_robot(self, what: str) -> None:
        if not self._connected():
            raise PalmpickError(f"{what}: no robot is connected (Communication: Connect)")

    def set_mode(self, mode: str) -> None:
        with self._lock:
            self._needs_robot(f"mode {mode}")
            self._loop.set_mode(mode)

    def set_collaborative(self, on: bool) -> None:
        with self._lock:
            self._needs_robot("collaborative control")
            self._loop.set_collaborative(on)

    def emergency_stop(self) -> None:
        with self._lock:
            if self._connected():
                self._loop.emergency_stop()

    def reset(self) -> str | None:
        """The interface's confirmed Reset: releases a latched stop, moves nothing (ControlLoop.reset)."""
        with self._lock:
            self._needs_robot("reset")
            return self._loop.reset(by="interface")

    def set_setting(self, key: str, value: object) -> None:
        with self._lock:
            if key in ("keepout_add", "keepout_replace"):  # the gate checks a box against where the arm is
                self._needs_robot("a keep-out box")
            self._loop.set_setting(key, value)

    def snapshot(self) -> dict[str, Payload]:
        with self._lock:
            return self._loop.snapshot()
