"""The records behind `palmpick replay`: the frame path (track.py) run over a recording.

    HandFrame -> steering hand -> filter -> mapping -> IK -> frame record
              -> tap detector -> double tap -> pick event

The path itself (the steering hand, the filter, the mapping of eq. 28, the IK with the four-step choice,
the trigger) is track.py's, the same the live loop runs; this module owns the output records and the IK's
seed (the previous frame's joints as the smoothness reference). An unreachable target gives joints_deg
null and its reason, never a forced solution.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from palmpick.config import RobotConfig, load_config
from palmpick.hand.config import SIDES
from palmpick.hand.frame import HandFrame
from palmpick.hand.intake import FrameStats
from palmpick.hand.steering import steering_hand
from palmpick.track import FramePath

__all__ = ["Pipeline", "run", "steering_hand"]


@dataclass
class Pipeline:
    hand_side: str = "right"
    config: RobotConfig | None = None  # None: the paper's robot (palmpick/configs/paper.toml)
    # the IK's first smoothness reference (None: the nearest solution to nothing in particular); the loop
    # seeds its own with the ready pose when it starts tracking
    seed_deg: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.hand_side not in SIDES:
            raise ValueError(f"hand_side must be one of {SIDES}, got {self.hand_side!r}")
        if self.config is None:
            self.config = load_config()
        c = self.config
        self.path = FramePath(filter=c.filter, mapping=c.mapping, arm=c.arm, trigger=c.trigger)
        self._prev_joints = self.seed_deg
        self.taps = 0
        self.picks = 0

    def step(self, frame: HandFrame) -> tuple[dict[str, Any], list[dict[str, Any]]]:
        """One frame through the chain: (frame record, events at this frame)."""
        out = self.path.step(frame, self.hand_side, self._prev_joints)
        hand = out.hand
        record: dict[str, Any] = {
            "type": "frame",
            "timestamp": frame.timestamp_us,
            "frame_id": frame.frame_id,
            "hand": None if hand is None else {"id": hand.id, "side": hand.side, "rule": out.rule},
            "palm_raw": None if hand is None else list(hand.palm_position),
            "palm_filtered": None,
            "target_m": None,
            "joints_deg": None,
        }
        if out.error is not None:
            record["error"] = out.error
        if out.mapped is not None and out.palm_mm is not None:
            if out.joints_deg is not None:
                self._prev_joints = out.joints_deg
            record["palm_filtered"] = [float(v) for v in out.palm_mm]
            record["target_m"] = list(out.mapped.target_m)
            record["joints_deg"] = None if out.joints_deg is None else [float(v) for v in out.joints_deg]
            record["clamped"] = list(out.mapped.clamped)
            record["reason"] = out.reason
        self.taps += len(out.detection.taps)
        self.picks += out.detection.pick is not None
        return record, out.detection.events()

    def summary(self, stats: FrameStats) -> dict[str, Any]:
        return {
            "type": "summary",
            "frames": stats.frames,
            "dropped": stats.dropped,
            "taps": self.taps,
            "picks": self.picks,
            "hand_side": self.hand_side,
            "drop_reasons": dict(stats.reasons),
        }


def run(frames: Iterable[HandFrame], pipeline: Pipeline, stats: FrameStats) -> Iterator[dict[str, Any]]:
    """Every record of a run: frames and events in order, then the summary."""
    for frame in frames:
        record, events = pipeline.step(frame)
        yield record
        yield from events
    yield pipeline.summary(stats)
