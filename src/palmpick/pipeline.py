"""The per-frame pipeline behind `palmpick replay` (and, grown, the live loop): the data path of DESIGN.md.

    HandFrame -> steering hand -> filter -> mapping -> IK -> frame record
              -> tap detector -> double tap -> pick event

This module owns the first step (choosing the steering hand, raw palm) and the output records; the signal
stages (filter, mapping, IK, taps) plug in as they land (issue 4).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Any

from palmpick.hand.config import SIDES
from palmpick.hand.frame import Hand, HandFrame
from palmpick.hand.intake import FrameStats


def steering_hand(frame: HandFrame, side: str = "right") -> tuple[Hand | None, str]:
    """The hand that steers, and the rule that chose it (shown in the output).

    - one hand in view: it steers, whatever its side ("only");
    - several: the one of the configured side ("side");
    - several and no side sent (protocol v1): the one farthest toward that side along x ("x_order"): the
      Leap's +x is the operator's right.
    """
    if side not in SIDES:
        raise ValueError(f"side must be one of {SIDES}")
    if not frame.hands:
        return None, "none"
    if len(frame.hands) == 1:
        return frame.hands[0], "only"
    h = frame.hand(side)  # type: ignore[arg-type]
    if h is not None:
        return h, "side"
    if all(x.side is None for x in frame.hands):
        pick = max if side == "right" else min
        return pick(frame.hands, key=lambda x: x.palm_position[0]), "x_order"
    return None, "none"  # two hands, both of the other side: no steering hand


@dataclass
class Pipeline:
    hand_side: str = "right"

    def __post_init__(self) -> None:
        if self.hand_side not in SIDES:
            raise ValueError(f"hand_side must be one of {SIDES}, got {self.hand_side!r}")
        self.taps = 0
        self.picks = 0

    def step(self, frame: HandFrame) -> tuple[dict[str, Any], list[dict[str, Any]]]:
        """One frame through the chain: (frame record, events at this frame)."""
        hand, rule = steering_hand(frame, self.hand_side)
        record: dict[str, Any] = {
            "type": "frame",
            "timestamp": frame.timestamp_us,
            "frame_id": frame.frame_id,
            "hand": None if hand is None else {"id": hand.id, "side": hand.side, "rule": rule},
            "palm_raw": None if hand is None else list(hand.palm_position),
            "palm_filtered": None,
            "target_m": None,
            "joints_deg": None,
        }
        events: list[dict[str, Any]] = []
        return record, events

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
