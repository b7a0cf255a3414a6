"""Position servos with a speed limit, as a Dynamixel runs them in joint mode.

A Dynamixel in joint mode moves its internal goal toward Goal Position at the Moving Speed (addr 32,
e-manual MX-28 2.4.22 / AX-12A 3.4.24), 0 meaning the servo's top speed; it never exceeds its no-load
top speed. The simulator's actuators track that ramped set-point, so the speed limit is the servo's, not
MuJoCo's.
"""

from __future__ import annotations

import numpy as np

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
        """Write Goal Position and Moving Speed; returns the Protocol 1.0 error bits (bit 1: angle limit)."""
        g = np.asarray(goal_deg, dtype=float)
        if g.shape != (4,) or not np.all(np.isfinite(g)):
            return 1 << 6  # instruction error: nothing written
        if np.any(g < self.lo - 1e-9) or np.any(g > self.hi + 1e-9):
            return 1 << 1  # angle limit error: the servo refuses the goal (e-manual "Alarm LED")
        self.goal = g
        if speed_deg_s is None or speed_deg_s <= 0:
            self.speed = self.top.copy()
        else:
            # quantised like the register (0.114 / 0.111 rpm per unit), capped by the top speed
            q = np.array(
                [j.servo.value_to_speed(j.servo.speed_to_value(speed_deg_s)) for j in self.arm.joints]
            )
            self.speed = np.minimum(q, self.top)
        return 0

    def hold(self, at_deg) -> None:
        self.goal = np.asarray(at_deg, dtype=float).copy()
        self.setpoint = self.goal.copy()

    def advance(self, dt_s: float) -> np.ndarray:
        step = self.speed * dt_s
        self.setpoint = self.setpoint + np.clip(self.goal - self.setpoint, -step, step)
        return self.setpoint
