"""The pick sequence as a phase machine (paper 2.8.2): close, cut, twist, carry, open, return, done.

The simulator runs this class; the firmware runs the same phases from the same [pick] parameters
(control/pick_config.py). The knife interlock lives here: the knife is on only in the cutting phase, after
the gripper has closed, and never longer than knife_max_on_ms in one pick; a stop switches it off first.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from palmpick.control.pick_config import PickSequence
from palmpick.robots.base import PICK_AT_REST, PickPhase

log = logging.getLogger(__name__)

Pose = tuple[float, float, float, float]


@dataclass(frozen=True)
class PickOutputs:
    phase: PickPhase
    gripper_us: int
    twist_us: int
    knife_on: bool
    joint_goal: Pose | None  # None: the pick does not move the arm in this phase
    speed_deg_s: float


class PickRunner:
    def __init__(self, seq: PickSequence) -> None:
        self.seq = seq
        self.phase: PickPhase = PickPhase.IDLE
        self.picks_done = 0
        self.error: str | None = None
        self._t0 = 0.0  # start of the current phase
        self._knife_s = 0.0  # knife on-time in this pick
        self._knife_since: float | None = None
        self._hold: Pose = (0.0, 0.0, 0.0, 0.0)
        self._return: Pose = (0.0, 0.0, 0.0, 0.0)
        self.gripper_us = seq.gripper_open_us
        self.twist_us = seq.twist_neutral_us
        self._path: list[Pose] = []  # the waypoints of the current move
        self.speed_cap_deg_s = float("inf")  # the robot sets the moving speed the host sent

    def planned_path(self, hold_deg: Pose, return_deg: Pose) -> list[Pose]:
        """Every pose the pick passes through in order (hold, carry waypoints, drop, return waypoints,
        ready): what the host checks against the keep-out volumes before it allows the pick."""
        drop = self.seq.drop_pose_deg
        hold = tuple(float(x) for x in hold_deg)
        ret = tuple(float(x) for x in return_deg)
        return [
            hold,  # type: ignore[list-item]
            *self._via(hold[0]),
            *self._via(drop[0]),
            drop,
            *self._via(drop[0]),
            *self._via(ret[0]),
            ret,  # type: ignore[list-item]
        ]

    def _via(self, waist: float) -> list[Pose]:
        v = self.seq.carry_via_deg
        return [] if v is None else [(waist, v[0], v[1], v[2])]

    def _move(self, measured_deg) -> tuple[Pose, bool]:
        """The current waypoint of the move and whether the last one is reached."""
        while len(self._path) > 1 and self._arrived(measured_deg, self._path[0]):
            self._path.pop(0)
        return self._path[0], len(self._path) == 1 and self._arrived(measured_deg, self._path[0])

    @property
    def running(self) -> bool:
        return self.phase not in PICK_AT_REST

    def start(self, t_s: float, hold_deg: Pose, return_deg: Pose) -> None:
        if self.running:
            raise RuntimeError(f"a pick is already running (phase {self.phase})")
        self._hold = tuple(float(x) for x in hold_deg)  # type: ignore[assignment]
        self._return = tuple(float(x) for x in return_deg)  # type: ignore[assignment]
        self._knife_s = 0.0
        self._knife_since = None
        self.error = None
        self._enter(PickPhase.CLOSING, t_s)

    def stop(self, t_s: float, why: str = "stop") -> None:
        """Knife off first, then the phase ends; the arm holds where it is (the robot's job)."""
        self._knife_off(t_s)
        if self.running:
            self.error = why
            self._enter(PickPhase.ABORTED, t_s)

    @property
    def speed_deg_s(self) -> float:
        """The carry speed, never above the moving speed the host last sent (speed_cap_deg_s)."""
        return min(self.seq.carry_speed_deg_s, self.speed_cap_deg_s)

    def _enter(self, phase: PickPhase, t_s: float) -> None:
        log.debug("pick phase %s -> %s at %.3f s", self.phase, phase, t_s)
        self.phase = phase
        self._t0 = t_s
        drop = self.seq.drop_pose_deg
        if phase == PickPhase.CARRYING:  # back out of the tree, swing over, down to the basket
            self._path = [*self._via(self._hold[0]), *self._via(drop[0]), drop]

        elif phase == PickPhase.RETURNING:
            self._path = [*self._via(drop[0]), *self._via(self._return[0]), self._return]

    def _knife_off(self, t_s: float) -> None:
        if self._knife_since is not None:
            self._knife_s += t_s - self._knife_since
            self._knife_since = None

    def knife_on_s(self, t_s: float) -> float:
        extra = 0.0 if self._knife_since is None else t_s - self._knife_since
        return self._knife_s + extra

    def step(self, t_s: float, measured_deg) -> PickOutputs:
        s = self.seq
        el_ms = (t_s - self._t0) * 1000.0
        goal: Pose | None = None
        speed = self.speed_deg_s
        if self.phase == PickPhase.CLOSING:
            self.gripper_us = s.gripper_closed_us
            goal = self._hold
            if el_ms >= s.close_ms:
                self._enter(PickPhase.CUTTING, t_s)
        if self.phase == PickPhase.CUTTING:
            goal = self._hold
            # interlock: gripper closed (commanded, and its closing time has passed), bounded on-time
            may_cut = (
                self.gripper_us == s.gripper_closed_us and self.knife_on_s(t_s) < s.knife_max_on_ms / 1000
            )
            if may_cut and self._knife_since is None:
                self._knife_since = t_s
            if (t_s - self._t0) * 1000.0 >= s.cut_ms or not may_cut:
                self._knife_off(t_s)
                self._enter(PickPhase.TWISTING, t_s)
        if self.phase == PickPhase.TWISTING:
            goal = self._hold
            self.twist_us = s.twist_twisted_us
            if (t_s - self._t0) * 1000.0 >= s.twist_ms:
                self._enter(PickPhase.CARRYING, t_s)
        if self.phase == PickPhase.CARRYING:
            # the stalk is off: untwist on the way so the jaws open sideways over the basket
            self.twist_us = s.twist_neutral_us
            goal, arrived = self._move(measured_deg)
            if arrived:
                self._enter(PickPhase.RELEASING, t_s)
            elif (t_s - self._t0) * 1000.0 >= s.move_timeout_ms:  # the firmware's t_move_max, the same rule
                self.stop(t_s, "carry_timeout")
        if self.phase == PickPhase.RELEASING:
            goal = s.drop_pose_deg
            self.gripper_us = s.gripper_open_us
            if (t_s - self._t0) * 1000.0 >= s.release_ms:
                self._enter(PickPhase.RETURNING, t_s)
        if self.phase == PickPhase.RETURNING:
            goal, arrived = self._move(measured_deg)
            if arrived:
                self.picks_done += 1
                self._enter(PickPhase.DONE, t_s)
            elif (t_s - self._t0) * 1000.0 >= s.move_timeout_ms:
                self.stop(t_s, "return_timeout")
        knife = self._knife_since is not None
        return PickOutputs(self.phase, self.gripper_us, self.twist_us, knife, goal, speed)

    def _arrived(self, measured_deg, goal: Pose) -> bool:
        m = np.asarray(measured_deg, dtype=float)
        return bool(
            np.all(np.isfinite(m)) and np.max(np.abs(m - np.asarray(goal))) <= self.seq.arrive_tol_deg
        )
