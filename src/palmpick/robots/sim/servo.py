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
        self._physics = None
        if params is not None:
            p = [params[j.servo.name] for j in arm.joints]
            self._physics = tuple(
                np.array([float(x[key]) for x in p])
                for key in ("kp_nm_per_rad", "kv_nms_per_rad", "stall_torque_nm")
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
        bounded as the module's docstring says."""
        speed = self.speed
        to_go = self.goal - self.setpoint
        if self._physics is not None and inertia_kgm2 is not None:
            _kp, _kv, stall = self._physics
            brake = np.degrees(stall / np.asarray(inertia_kgm2, dtype=float))  # deg/s^2
            speed = np.minimum(speed, np.sqrt(2.0 * brake * np.abs(to_go)))
        step = speed * dt_s
        sp = self.setpoint + np.clip(to_go, -step, step)
        if self._physics is not None and present_deg is not None:
            kp, kv, stall = self._physics
            q = np.asarray(present_deg, dtype=float)
            w = np.radians(np.asarray(speed_deg_s, dtype=float))
            lead_hi = q + np.degrees((kv * w + stall) / kp)  # set-points above: more than +stall asked
            lead_lo = q + np.degrees((kv * w - stall) / kp)  # below: more than -stall
            # a profile at the saturating lead waits there for the shaft (it is never pulled back)
            up, down = sp > self.setpoint, sp < self.setpoint
            sp = np.where(up, np.minimum(sp, np.maximum(self.setpoint, lead_hi)), sp)
            sp = np.where(down, np.maximum(sp, np.minimum(self.setpoint, lead_lo)), sp)
        self.setpoint = sp
        return self.setpoint
