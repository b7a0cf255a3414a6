"""Position servos with a speed limit, as a Dynamixel runs them in joint mode.

A Dynamixel in joint mode moves its internal goal toward Goal Position at the Moving Speed (addr 32,
e-manual MX-28 2.4.22 / AX-12A 3.4.24), 0 meaning the servo's top speed; it never exceeds its no-load
top speed. The simulator's actuators track that ramped set-point, so the speed limit is the servo's, not
MuJoCo's. A goal's speeds are the lower computer's: synchronised, every joint arriving together, as the
register holds them (arm/motion.py, the one motion model the keep-out check also uses).
"""

from __future__ import annotations

import numpy as np

from palmpick.arm import motion
from palmpick.arm.model import ArmModel


class ServoBank:
    def __init__(self, arm: ArmModel, initial_deg) -> None:
        self.arm = arm
        self.top = arm.max_speed_deg_s  # (4,) no-load top speeds
        lim = arm.limits_deg
        self.lo, self.hi = lim[:, 0], lim[:, 1]
        self.setpoint = np.asarray(initial_deg, dtype=float).copy()
        self.goal = self.setpoint.copy()
        self.speed = self.top.copy()

    def set_goal(self, goal_deg, speed_deg_s: float | None) -> int:
        """Write Goal Position and the synchronised Moving Speeds for a move at speed_deg_s (None or <= 0: the
        servos' top speeds); returns the Protocol 1.0 error bits (bit 1: angle limit)."""
        g = np.asarray(goal_deg, dtype=float)
        if g.shape != (4,) or not np.all(np.isfinite(g)):
            return 1 << 6  # instruction error: nothing written
        if np.any(g < self.lo - 1e-9) or np.any(g > self.hi + 1e-9):
            return 1 << 1  # angle limit error: the servo refuses the goal (e-manual "Alarm LED")
        # from the servos' own set-points (where their profiles stand), as move_to scales from the present
        self.speed = motion.servo_speeds(self.arm, self.setpoint, g, speed_deg_s)
        self.goal = g
        return 0

    def hold(self, at_deg) -> None:
        self.goal = np.asarray(at_deg, dtype=float).copy()
        self.setpoint = self.goal.copy()

    def advance(self, dt_s: float) -> np.ndarray:
        step = self.speed * dt_s
        self.setpoint = self.setpoint + np.clip(self.goal - self.setpoint, -step, step)
        return self.setpoint
