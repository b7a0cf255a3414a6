"""The synthetic operator as a hand source (the HandSource protocol), at its own pace or as fast as
possible. Its frames pass FrameIntake like any other source's, so the counts mean the same."""

from __future__ import annotations

from collections.abc import Iterator

from palmpick.hand.frame import HandFrame
from palmpick.hand.intake import FrameIntake, FrameStats
from palmpick.hand.sources.replay import paced
from palmpick.hand.sources.synthetic.script import session
from palmpick.record.leap_json import frame_to_leap_json


class SyntheticSource:
    name = "synthetic"

    def __init__(self, seed: int = 0, targets: int = 5, noise: str = "recorded", speed: float = 1.0) -> None:
        self.frames, self.operator = session(seed, targets, noise)
        self.speed = speed
        self.stats = FrameStats()
        self._closed = False

    def __iter__(self) -> Iterator[HandFrame]:
        intake = FrameIntake(self.stats, source="synthetic")

        def checked() -> Iterator[HandFrame]:
            for f in self.frames:
                if self._closed:
                    return
                out = intake.accept(frame_to_leap_json(f))
                if out is not None:
                    yield out

        return paced(checked(), self.speed)

    def close(self) -> None:
        self._closed = True
