"""The gate every source's messages pass: parse, check the stream's order, count what is dropped.

One FrameIntake per stream. It keeps a FingerTyper (stable v1 finger types) and the last good timestamp:
a frame whose timestamp does not increase is dropped (a replayed or reordered frame would make the filter
see time run backwards). Frame-id gaps are not errors: v1 and 54/57 fps v6 data step ids by 2.
"""

from __future__ import annotations

import logging
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

from palmpick.hand.fingers import FingerTyper
from palmpick.hand.frame import HandFrame
from palmpick.hand.parse import FrameError, parse_frame

log = logging.getLogger(__name__)


@dataclass
class FrameStats:
    """Counts of one stream. `dropped` = sum of `reasons`; `other` counts version/event messages."""

    frames: int = 0  # good frames passed on
    dropped: int = 0
    other: int = 0
    reasons: Counter = field(default_factory=Counter)
    last_error: str | None = None

    def drop(self, reason: str, message: str) -> None:
        self.dropped += 1
        self.reasons[reason] += 1
        self.last_error = message

    def as_dict(self) -> dict[str, Any]:
        return {"frames": self.frames, "dropped": self.dropped, "reasons": dict(self.reasons)}


class FrameIntake:
    def __init__(self, stats: FrameStats | None = None, source: str = "") -> None:
        self.stats = stats if stats is not None else FrameStats()
        self.typer = FingerTyper()
        self.source = source
        self._last_ts: int | None = None
        self.version: int | None = None
        self.events: list[dict[str, Any]] = []

    def restart(self) -> None:
        """A new stream on the same source (the service restarted): its clock and hand ids start afresh,
        so the order check and the finger typing start afresh too; the counts go on."""
        self._last_ts = None
        self.typer = FingerTyper()

    def drop(self, reason: str, message: str) -> None:
        self.stats.drop(reason, message)
        # debug, not warning: a bad stream drops many frames and the summary reports the count
        log.debug("%s: dropped a frame (%s): %s", self.source, reason, message)

    def accept(self, obj: object) -> HandFrame | None:
        """A HandFrame, or None for a message that is not a frame (version, event) or a dropped one."""
        if isinstance(obj, dict) and "id" not in obj and "timestamp" not in obj:
            if "version" in obj:
                self.version = obj["version"] if isinstance(obj["version"], int) else None
                self.stats.other += 1
                return None
            if "event" in obj:
                self.events.append(obj["event"])
                self.stats.other += 1
                return None
        try:
            frame = parse_frame(obj, self.typer)
        except FrameError as exc:
            self.drop(exc.reason, str(exc))
            return None
        if self._last_ts is not None and frame.timestamp_us <= self._last_ts:
            self.drop("out_of_order", f"timestamp {frame.timestamp_us} after {self._last_ts}")
            return None
        self._last_ts = frame.timestamp_us
        self.stats.frames += 1
        return frame
