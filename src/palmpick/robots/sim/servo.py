"""Position servos with a speed limit, as a Dynamixel runs them in joint mode.

A Dynamixel in joint mode moves its internal goal toward Goal Position at the Moving Speed (addr 32,
e-manual MX-28 2.4.22 / AX-12A 3.4.24), 0 meaning the servo's top speed; it never exceeds its no-load
top speed. The simulator's actuators track that ramped set-point, so the speed limit is the servo's, not
MuJoCo's. A goal's speeds are the lower computer's: synchronised, every joint arriving together, as the
register holds them (arm/motion.py, the one motion model the keep-out check also uses).

The set-point is the servo controller's, and a controller's output is bounded by its motor's torque (the
stall torque of the e-manuals' specifications, MX-28 2.5 N m and AX-12A 1.5 N m at 12 V; Max Torque, addr 14,
and Torque Limit, addr 34, cap the output at it). Two things a free-running ramp would do thus cannot happen
on a real servo:
- the set-point never leads the shaft by more than the error at which the actuator already gives its full
  torque (kp e - kv w = +-stall, sim_params.toml's gains): a lead beyond that pulls no harder, it only winds
  up an error the joint must unwind later as overshoot. A joint that lags at top speed (the torque falls to
  zero at the no-load speed) holds its set-point back instead of letting it run away;
- the set-point slows into its goal no faster than the stall torque can brake the joint's inertia (the
  joint's own diagonal of the mass matrix, MuJoCo's MjData.M): v <= sqrt(2 a d), a = stall / I. A servo's
  profile decelerates into its goal (the MX-28's Goal Acceleration, addr 73); a set-point that stops dead in
  front of a joint at top speed asks for more braking than the motor has, and the joint coasts past its
  goal, and past a goal near the angle limit past the limit (the CW/CCW Angle Limits, addr 6 and 8, bound
  the goal, not the shaft).
"""

from __future__ import annotations

import math

import numpy as np

from palmpick.arm import motion
from palmpick.arm.model import ArmModel


class ServoBank:
    def __init__(self, arm: ArmModel, initial_deg, params: dict | None = None) -> None:
        """params: sim_params.toml's [servo.MODEL] tables by model name (their kp, kv and stall torque bound
        the set-point's lead and deceleration); None: a free ramp (the speed limit alone)."""
        self.arm = arm
        self.top = arm.max_speed_deg_s  # (4,) no-load top speeds
        lim = arm.limits_deg
        self.lo, self.hi = lim[:, 0], lim[:, 1]
        self.setpoint = np.asarray(initial_deg, dtype=float).copy()
        self.goal = self.setpoint.copy()
        self.speed = self.top.copy()
        self._physics: tuple[list[float], list[float], list[float]] | None = None
        if params is not None:
            p = [params[j.servo.name] for j in arm.joints]
            # in degrees: the lead at rest (stall / kp), the lead a speed adds (kv w / kp, w in deg/s here:
            # the radians cancel), and stall torque itself for the braking bound (a = stall / I, in deg/s^2)
            self._physics = (
                [math.degrees(x["stall_torque_nm"] / x["kp_nm_per_rad"]) for x in p],
                [x["kv_nms_per_rad"] / x["kp_nm_per_rad"] for x in p],
                [math.degrees(x["stall_torque_nm"]) for x in p],
            )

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

    def advance(self, dt_s: float, present_deg=None, speed_deg_s=None, inertia_kgm2=None) -> np.ndarray:
        """The set-points dt_s later; with the joints' present positions, speeds and inertias (and params)
        bounded as the module's docstring says. Four joints: plain floats cost a fifth of numpy's calls."""
        if self._physics is None or present_deg is None:
            step = self.speed * dt_s
            self.setpoint = self.setpoint + np.clip(self.goal - self.setpoint, -step, step)
            return self.setpoint
        rest, per_speed, stall_deg = self._physics
        sp_old, goal, top = self.setpoint.tolist(), self.goal.tolist(), self.speed.tolist()
        q, w = np.asarray(present_deg, dtype=float).tolist(), np.asarray(speed_deg_s, dtype=float).tolist()
        inertia = None if inertia_kgm2 is None else np.asarray(inertia_kgm2, dtype=float).tolist()
        out = []
        for i, (s0, g) in enumerate(zip(sp_old, goal, strict=True)):
            to_go = g - s0
            v = top[i]
            if inertia is not None:  # v <= sqrt(2 a d): the stall torque brakes the joint by the goal
                v = min(v, math.sqrt(2.0 * stall_deg[i] / inertia[i] * abs(to_go)))
            step = v * dt_s
            s1 = s0 + min(max(to_go, -step), step)
            lead = per_speed[i] * w[i]  # kp e = kv w: the lead that only holds the speed
            if s1 > s0:  # at the saturating lead the profile waits for the shaft (never pulled back)
                s1 = min(s1, max(s0, q[i] + lead + rest[i]))
            elif s1 < s0:
                s1 = max(s1, min(s0, q[i] + lead - rest[i]))
            out.append(s1)
        self.setpoint = np.array(out)
        return self.setpoint
