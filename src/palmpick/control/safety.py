"""Safety, enforced in one place whatever the backend: every joint command passes through SafetyGate.

Rules: joint limits (with a margin); each step bounded by the servo's top speed and the
configured moving speed (paper 2.8.3's settings window) over the elapsed time, itself capped after a gap
so a stream that comes back after a loss never jumps; a lost, unsure or out-of-box hand holds; an
unreachable target holds the last good pose and says why; keep-out volumes on the target and along the
motion; an emergency stop latches until reset; no pick while a pick runs or while the arm is far from its
target.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace

import numpy as np

from palmpick.arm.model import ArmModel
from palmpick.control.keepout import KeepOut
from palmpick.control.safety_config import KeepOutBox, SafetyConfig
from palmpick.hand.frame import Hand, InteractionBox

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Command:
    """What the gate lets through: joints to send (D-H deg), the speed to send them at, and why it held."""

    joints_deg: tuple[float, float, float, float]
    speed_deg_s: float
    held: bool
    reason: str | None  # None when the command follows the target
    limited: bool  # the step was shortened by the speed bound


class SafetyGate:
    def __init__(self, arm: ArmModel, cfg: SafetyConfig) -> None:
        self.arm = arm
        self.cfg = cfg
        self.keepout = KeepOut(arm, cfg)
        lim = arm.limits_deg
        self.lo = lim[:, 0] + cfg.limit_margin_deg
        self.hi = lim[:, 1] - cfg.limit_margin_deg
        self._limits = [tuple(r) for r in lim.tolist()]
        self._lo_m, self._hi_m = self.lo.tolist(), self.hi.tolist()
        self.servo_max = arm.max_speed_deg_s
        self.moving_speed = cfg.moving_speed_deg_s
        self._last: np.ndarray | None = None
        self.stopped = False
        self.runtime_boxes: list[str] = []  # names of the keep-out boxes the operator added

    def add_keepout(self, box: KeepOutBox, measured_deg) -> None:
        """A user's keep-out box, added at run time (the settings window). Refused, changing nothing, when
        its name is taken or the arm already stands in it (it could then never move out)."""
        if any(b.name == box.name for b in self.cfg.keepout):
            raise ValueError(f"a keep-out box is already called {box.name!r}")
        self._set_boxes((*self.cfg.keepout, box), box, measured_deg)
        self.runtime_boxes.append(box.name)

    def replace_keepout(self, box: KeepOutBox, measured_deg, config_boxes: bool = False) -> None:
        """Move or resize the box of that name. The robot config's boxes (pedestal, basket, ...) change only
        with `config_boxes` (the page's explicit unlock), for this session: the config file stays as it is.
        Refused, changing nothing, when the arm stands in the new box."""
        self._check_changeable(box.name, config_boxes)
        boxes = tuple(box if b.name == box.name else b for b in self.cfg.keepout)
        self._set_boxes(boxes, box, measured_deg)

    def remove_keepout(self, name: str, config_boxes: bool = False) -> None:
        """A box added at run time goes; a robot config's box only with `config_boxes`, for this session."""
        self._check_changeable(name, config_boxes)
        if name in self.runtime_boxes:
            self.runtime_boxes.remove(name)
        self.cfg = replace(self.cfg, keepout=tuple(b for b in self.cfg.keepout if b.name != name))
        self.keepout = KeepOut(self.arm, self.cfg)

    def _check_changeable(self, name: str, config_boxes: bool) -> None:
        if not any(b.name == name for b in self.cfg.keepout):
            raise ValueError(f"there is no keep-out box {name!r}")
        if name not in self.runtime_boxes and not config_boxes:
            raise ValueError(
                f"{name!r} is one of the robot config's keep-out boxes: unlock them first (they change for "
                "this session only)"
            )

    def _set_boxes(self, boxes: tuple[KeepOutBox, ...], new: KeepOutBox, measured_deg) -> None:
        cfg = replace(self.cfg, keepout=boxes)
        keepout = KeepOut(self.arm, cfg)
        hit = keepout.violation(np.asarray(measured_deg, dtype=float))
        if hit == new.name:
            raise ValueError(f"the arm is inside the box {new.name!r}: move it out first")
        self.cfg, self.keepout = cfg, keepout

    # -- state ------------------------------------------------------------------------------------------
    def reset(self, measured_deg) -> None:
        """Start from where the arm is (start-up ramps from here; never a jump to the first target)."""
        q = np.asarray(measured_deg, dtype=float)
        if q.shape != (4,) or not np.all(np.isfinite(q)):
            raise ValueError(f"measured joints must be 4 finite D-H angles, got {measured_deg!r}")
        self._last = q.copy()

    @property
    def last(self) -> np.ndarray:
        if self._last is None:
            raise RuntimeError("SafetyGate.reset(measured) must be called before the first command")
        return self._last

    def set_moving_speed(self, deg_s: object) -> None:  # the settings window's value, checked here
        if not (isinstance(deg_s, int | float) and math.isfinite(deg_s) and 1.0 <= deg_s <= 1000.0):
            raise ValueError(f"moving speed must be 1..1000 deg/s, got {deg_s!r}")
        self.moving_speed = float(deg_s)

    def speed_bound(self, speed_deg_s: float | None = None) -> np.ndarray:
        """Per-joint bound: the servo's top speed, the configured moving speed, and any requested speed."""
        v = np.minimum(self.servo_max, self.moving_speed)
        if speed_deg_s is None:
            return v
        if speed_deg_s is not None and math.isfinite(speed_deg_s) and speed_deg_s > 0:
            v = np.minimum(v, speed_deg_s)
        return v

    def emergency_stop(self, measured_deg=None) -> None:
        self.stopped = True
        if measured_deg is not None and np.all(np.isfinite(measured_deg)):
            self._last = np.asarray(measured_deg, dtype=float).copy()

    def release_stop(self, measured_deg) -> None:
        self.stopped = False
        self.reset(measured_deg)

    # -- the gate ---------------------------------------------------------------------------------------
    # Plain floats on four joints: this runs every frame (bench loop), numpy's per-call cost would dominate.
    def step(
        self, target_deg, dt_s: float, reason: str | None = None, speed_deg_s: float | None = None
    ) -> Command:
        """One command toward target_deg (None = hold, with reason) after dt_s seconds of the loop's clock."""
        last = self.last
        v = self.speed_bound(speed_deg_s).tolist()
        vcmd = max(v)
        if self.stopped:
            return self._hold("stopped", vcmd)
        if target_deg is None:
            return self._hold(reason or "no_target", vcmd)
        try:
            q = [float(x) for x in target_deg]
        except (TypeError, ValueError):
            return self._hold("bad_target", vcmd)
        if len(q) != 4 or not all(math.isfinite(x) for x in q):
            return self._hold("bad_target", vcmd)
        lim = self._limits
        if any(x < lo - 1e-6 or x > hi + 1e-6 for x, (lo, hi) in zip(q, lim, strict=True)):
            return self._hold("joint_limit", vcmd)
        q = [min(max(x, lo), hi) for x, lo, hi in zip(q, self._lo_m, self._hi_m, strict=True)]  # the margin
        dt = dt_s if isinstance(dt_s, int | float) and math.isfinite(dt_s) and dt_s > 0 else 0.0
        dt = min(dt, self.cfg.max_step_dt_s)
        lastl = last.tolist()
        cmd, limited = [], False
        for x, a, vi in zip(q, lastl, v, strict=True):
            b = vi * dt
            d = x - a
            if d > b:
                d, limited = b, limited or d > b + 1e-12
            elif d < -b:
                d, limited = -b, limited or d < -b - 1e-12
            cmd.append(a + d)
        # one keep-out pass: the target, where the arm is, and the motion from there to this command
        if max(abs(c - a) for c, a in zip(cmd, lastl, strict=True)) <= self.keepout.motion_step_deg:
            poses = np.array([q, lastl, cmd])
        else:
            poses = np.vstack([np.array([q]), self.keepout.motion_poses(last, cmd, vcmd)])
        hits = self.keepout.violations(poses)
        if hits[0] is not None:
            return self._hold(f"keepout:{hits[0]}", vcmd)
        if hits[1] is None:  # an arm already inside a volume may move (out); one outside may not enter
            hit = next((h for h in hits[2:] if h is not None), None)
            if hit is not None:
                return self._hold(f"keepout:{hit}", vcmd)
        self._last = np.array(cmd)
        return Command((cmd[0], cmd[1], cmd[2], cmd[3]), vcmd, False, reason, limited)

    def _hold(self, reason: str, speed: float) -> Command:
        q = self.last.tolist()
        return Command((q[0], q[1], q[2], q[3]), speed, True, reason, False)

    # -- checks that are not joint commands -------------------------------------------------------------
    def hand_hold_reason(self, hand: Hand | None, box: InteractionBox | None) -> str | None:
        """Why this hand must not steer: lost, non-finite, unsure, or out of the box by more than a margin."""
        if hand is None:
            return "hand_lost"
        p = hand.palm_position
        if not all(isinstance(c, int | float) and math.isfinite(c) for c in p):
            return "bad_frame"
        if hand.confidence is not None and (
            not math.isfinite(hand.confidence) or hand.confidence < self.cfg.min_confidence
        ):
            return "low_confidence"
        if box is not None:
            m = self.cfg.hand_margin_mm
            for c, centre, size in zip(p, box.center, box.size, strict=True):
                if abs(c - centre) > size / 2.0 + m:
                    return "out_of_box"
        return None

    def pick_refusal(self, pick_running: bool, can_pick: bool, measured_deg, target_deg=None) -> str | None:
        """Why a pick trigger must be refused now, or None to allow it.

        far_from_target: the arm (measured) is further than pick_max_error_deg from where the hand points
        (target_deg, the IK solution; default the last command) on some joint.
        """
        if self.stopped:
            return "stopped"
        if not can_pick:
            return "cannot_pick"
        if pick_running:
            return "pick_running"
        m = np.asarray(measured_deg, dtype=float)
        if not np.all(np.isfinite(m)):
            return "no_feedback"
        goal = self.last if target_deg is None else np.asarray(target_deg, dtype=float)
        if not np.all(np.isfinite(goal)) or float(np.max(np.abs(m - goal))) > self.cfg.pick_max_error_deg:
            return "far_from_target"
        return None

    def path_refusal(self, poses, speed_deg_s: float | None = None) -> str | None:
        """Check a sequence of joint poses (e.g. here -> drop -> ready), each move sent at speed_deg_s (None:
        the gate's speed bound), against the keep-out volumes along the synchronised motion between them."""
        speed = float(np.max(self.speed_bound(speed_deg_s)))
        for a, b in zip(poses[:-1], poses[1:], strict=True):
            hit = self.keepout.motion_violation(a, b, speed)
            if hit is not None:
                return f"keepout:{hit}"
        return None
