"""The frame path: one hand frame -> the steering hand, the filtered palm, the mapped target, the IK answer
and the trigger's events. Replay (pipeline.py) and the live loop (control/loop.py) both run it.

    HandFrame -> steering hand -> filter -> mapping -> IK -> (taps, pick)

Its stages come from the robot config's sections, given one by one: [filter] (signal/chain.py), [mapping]
(mapping.py, eq. 28), the arm (the IK with the four-step choice of eqs. 6-22, arm/selection.py, seeded by
the caller's previous joints) and [trigger] (signal/trigger.py: taps and the double tap). What the loop
adds on top (the ramp to ready, modes, clutch, holds, the safety gate, the robot) is the loop's own: it
calls the stages one by one and puts its own steps between them; `step` runs them all, for replay.

Everything here is imported when the path is built: nothing is imported while frames flow
(tests/test_frame_path_imports.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from palmpick.arm.model import ArmModel
from palmpick.arm.selection import solve_fast
from palmpick.hand.frame import Hand, HandFrame, InteractionBox
from palmpick.hand.steering import Rule, steering_hand
from palmpick.mapping import Mapper, MappingConfig, MapResult
from palmpick.signal.base import SignalError
from palmpick.signal.chain import FilterChain, FilterConfig
from palmpick.signal.taps import Tap
from palmpick.signal.trigger import Pick, PickTrigger, TriggerConfig


class Detector(Protocol):
    """What the path needs of a pick trigger: signal/trigger.py's PickTrigger, or the remote station's
    RemoteTrigger (the operator's station detected the gesture already)."""

    def reset(self) -> None: ...

    def update(self, frame: HandFrame) -> tuple[list[Tap], Pick | None]: ...

    def tracker_stats(self) -> dict[str, Any]: ...


@dataclass
class Detection:
    """The trigger's answer at one frame: the taps recognised and the pick (double tap) or None."""

    taps: list[Tap] = field(default_factory=list)
    pick: Pick | None = None

    def events(self) -> list[dict[str, Any]]:
        """The events as replay writes them and the loop publishes them ("tap", "pick")."""
        out = [tap.as_event() for tap in self.taps]
        if self.pick is not None:
            out.append(self.pick.as_event())
        return out


@dataclass
class Tracked:
    """One frame through the whole path (`FramePath.step`)."""

    hand: Hand | None
    rule: Rule
    palm_mm: np.ndarray | None = None  # filtered (Leap mm)
    mapped: MapResult | None = None
    joints_deg: np.ndarray | None = None  # None: unreachable (see reason) or no palm
    reason: str | None = None
    detection: Detection = field(default_factory=Detection)
    error: str | None = None  # a sample a stage refused (FrameIntake's checks make it unreachable)


class FramePath:
    """The stages of the frame path, built once from the config sections they need."""

    def __init__(
        self,
        *,
        filter: FilterConfig,
        mapping: MappingConfig,
        arm: ArmModel,
        trigger: TriggerConfig,
        chain: FilterChain | None = None,
        detector: Detector | None = None,
    ) -> None:
        """`chain` / `detector`: stages built elsewhere (the remote station's empty filter and its
        operator's trigger); by default, the ones the sections describe."""
        self.arm = arm
        self.filter = chain if chain is not None else FilterChain(filter)
        self.mapper = Mapper(mapping)
        self.trigger: Detector = detector if detector is not None else PickTrigger(trigger)

    # -- the stages, one by one (the loop's way) -----------------------------------------------------
    def smooth(self, t_us: int, palm_mm: ArrayLike) -> np.ndarray:
        """The filter chain; raises SignalError for a sample it cannot take."""
        return self.filter.update(t_us, palm_mm)

    def target(self, palm_mm: np.ndarray, box: InteractionBox | None, gain: float = 1.0) -> MapResult:
        """The mapping of eq. 28; `gain` scales the hand's motion about the box centre first (the settings
        window's sensitivity: more sensitive = the same arm motion for a smaller hand motion)."""
        if gain != 1.0:
            centre = np.asarray(self.mapper.box_for(box).center, dtype=float)
            palm_mm = centre + gain * (palm_mm - centre)
        return self.mapper.map(palm_mm, box)

    def solve(self, target_m: ArrayLike, seed_deg: ArrayLike | None) -> tuple[np.ndarray | None, str | None]:
        """IK with the four-step choice (eqs. 6-22): the nearest valid solution to the seed, or why none."""
        return solve_fast(self.arm, target_m, seed_deg)

    def detect(self, frame: HandFrame) -> Detection:
        """The trigger on this frame (raises SignalError / ValueError for a frame it cannot read)."""
        taps, pick = self.trigger.update(frame)
        return Detection(list(taps), pick)

    def reset(self) -> None:
        """Forget the past: the filter and the trigger start again (tracking restarts, a robot switched)."""
        self.filter.reset()
        self.trigger.reset()

    def gesture(self) -> str | None:
        """The harvest gesture this path's trigger detects; None when the operator's station detects it."""
        return self.trigger.cfg.gesture if isinstance(self.trigger, PickTrigger) else None

    def tracker_stats(self) -> dict[str, Any]:
        """The tracker's frame rate and the frames the detector's outlier stage rejected (the hand panel's
        readout); empty when the detector is the operator station's (it ran there)."""
        return self.trigger.tracker_stats()

    def set_gesture(self, gesture: str) -> None:
        """The harvest gesture the operator chose (paper 2.8.3, the settings window): a new trigger."""
        current = self.trigger
        if not isinstance(current, PickTrigger):
            raise ValueError(
                "this session's pick trigger is the operator station's: its gesture is chosen there"
            )
        self.trigger = PickTrigger(replace(current.cfg, gesture=gesture))

    # -- all of it (replay's way) --------------------------------------------------------------------
    def step(self, frame: HandFrame, side: str, seed_deg: ArrayLike | None) -> Tracked:
        """One frame through every stage. A frame with no steering hand restarts the filter (the hand
        vanished: never smooth across the gap from a stale palm); an unreachable target gives no joints
        and its reason, never a forced solution."""
        hand, rule = steering_hand(frame, side)
        out = Tracked(hand, rule)
        if hand is None:
            self.filter.reset()
        else:
            try:
                out.palm_mm = self.smooth(frame.timestamp_us, hand.palm_position)
            except SignalError as exc:  # restart rather than stop the stream
                out.error = str(exc)
                self.filter.reset()
            if out.palm_mm is not None:
                out.mapped = self.target(out.palm_mm, frame.interaction_box)
                out.joints_deg, out.reason = self.solve(out.mapped.target_m, seed_deg)
        try:
            out.detection = self.detect(frame)
        except SignalError as exc:
            out.error = str(exc)
        return out
