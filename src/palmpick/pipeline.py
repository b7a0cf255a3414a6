"""The per-frame pipeline behind `palmpick replay` (and, grown, the live loop): the data path of DESIGN.md.

    HandFrame -> steering hand -> filter -> mapping -> IK -> frame record
              -> tap detector -> double tap -> pick event

This module owns the first step (choosing the steering hand, raw palm) and the output records; the signal
stages come from the robot config: [filter] (signal/chain.py), [mapping] (mapping.py, eq. 28), the IK with
the four-step choice (arm/selection.py, the previous frame's joints as the smoothness reference) and [trigger]
(signal/trigger.py: taps and the double tap). A frame with no steering hand restarts the filter (the hand
vanished: never smooth across the gap from a stale palm); an unreachable target gives joints_deg null and
its reason, never a forced solution.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Any

from palmpick.arm.selection import solve_fast
from palmpick.config import RobotConfig, load_config
from palmpick.hand.config import SIDES
from palmpick.hand.frame import Hand, HandFrame
from palmpick.hand.intake import FrameStats
from palmpick.mapping import Mapper
from palmpick.signal.base import SignalError
from palmpick.signal.chain import FilterChain
from palmpick.signal.trigger import PickTrigger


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
    config: RobotConfig | None = None  # None: the paper's robot (palmpick/configs/paper.toml)

    def __post_init__(self) -> None:
        if self.hand_side not in SIDES:
            raise ValueError(f"hand_side must be one of {SIDES}, got {self.hand_side!r}")
        if self.config is None:
            self.config = load_config()
        self.filter = FilterChain(self.config.filter)
        self.mapper = Mapper(self.config.mapping)
        self.trigger = PickTrigger(self.config.trigger)
        self._prev_joints = None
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
        if hand is None:
            self.filter.reset()
        else:
            try:
                palm = self.filter.update(frame.timestamp_us, hand.palm_position)
            except SignalError as exc:
                # cannot happen after FrameIntake's checks; if it does, restart rather than stop the stream
                record["error"] = str(exc)
                self.filter.reset()
                palm = None
            if palm is not None:
                m = self.mapper.map(palm, frame.interaction_box)
                joints, reason = solve_fast(self.config.arm, m.target_m, self._prev_joints)
                if joints is not None:
                    self._prev_joints = joints
                record["palm_filtered"] = [float(v) for v in palm]
                record["target_m"] = list(m.target_m)
                record["joints_deg"] = None if joints is None else [float(v) for v in joints]
                record["clamped"] = list(m.clamped)
                record["reason"] = reason
        try:
            taps, pick = self.trigger.update(frame)
        except SignalError as exc:  # FrameIntake's checks make this unreachable from a source; say so if not
            record["error"] = str(exc)
            taps, pick = [], None
        for tap in taps:
            self.taps += 1
            events.append(
                {
                    "type": "tap",
                    "timestamp": frame.timestamp_us,
                    "fingers": sorted(tap.fingers),
                    "hand": tap.hand,
                    "lowest": tap.t_low_us,
                }
            )
        if pick is not None:
            self.picks += 1
            events.append(pick.as_event())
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
