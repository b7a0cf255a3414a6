"""What every hand source is: an iterable of HandFrames with counts, that can be stopped.

Real: LeapWebSocketSource (leap_ws.py), LeapCSource (leapc.py). Recorded: ReplaySource (replay.py).
Simulated: SyntheticSource (synthetic/source.py). A caller picks one by name and never falls back to
another by itself: a missing device raises DeviceNotFound.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Protocol, runtime_checkable

from palmpick.hand.frame import HandFrame
from palmpick.hand.intake import FrameStats


@runtime_checkable
class HandSource(Protocol):
    name: str
    stats: FrameStats

    def __iter__(self) -> Iterator[HandFrame]: ...

    def close(self) -> None: ...
