"""Replay a recording as a HandFrame stream, as fast as possible or at the recorded pace.

Every format of palmpick.hand.sources.formats is read; every message passes FrameIntake, so bad frames
are dropped and counted in the FrameStats the caller passes, and the stream goes on.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

from palmpick.hand.frame import HandFrame
from palmpick.hand.intake import FrameIntake, FrameStats
from palmpick.hand.parse import FrameError, parse_frame
from palmpick.hand.sources.formats import BadItem, RecordingError, iter_messages, recording_metadata

__all__ = [
    "FrameError",
    "FrameStats",
    "RecordingError",
    "ReplaySource",
    "paced",
    "parse_frame",
    "read_recording",
    "recording_metadata",
]


def read_recording(path: str | Path, stats: FrameStats | None = None) -> Iterator[HandFrame]:
    """The good frames of a recording, in order; bad ones are counted in `stats` (if given).

    Raises RecordingError only when the file as a whole cannot be read.
    """
    intake = FrameIntake(stats, source=str(path))
    for item in iter_messages(path):
        if isinstance(item, BadItem):
            intake.drop(item.reason, f"{item.where}: {item.detail}")
            continue
        frame = intake.accept(item)
        if frame is not None:
            yield frame


def paced(
    frames: Iterable[HandFrame],
    speed: float = 1.0,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
) -> Iterator[HandFrame]:
    """Yield frames at the pace of their device timestamps (x speed); speed <= 0 means no waiting."""
    t0: float | None = None
    ts0 = 0
    for frame in frames:
        if speed > 0:
            if t0 is None:
                t0, ts0 = clock(), frame.timestamp_us
            due = t0 + (frame.timestamp_us - ts0) / 1e6 / speed
            wait = due - clock()
            if wait > 0:
                sleep(wait)
        yield frame


class ReplaySource:
    """A recording as a hand source (the HandSource protocol): iterate for frames, `stats` for counts."""

    name = "replay"

    def __init__(self, path: str | Path, speed: float = 0.0) -> None:
        self.path = Path(path)
        self.speed = speed
        self.stats = FrameStats()
        self._closed = False
        if not self.path.is_file():
            raise RecordingError(f"no such recording: {self.path}")

    def __iter__(self) -> Iterator[HandFrame]:
        def until_closed() -> Iterator[HandFrame]:
            for f in read_recording(self.path, self.stats):
                if self._closed:  # a stopped source stops, as every HandSource does (sources/base.py)
                    return
                yield f

        return paced(until_closed(), self.speed)

    def close(self) -> None:
        self._closed = True
