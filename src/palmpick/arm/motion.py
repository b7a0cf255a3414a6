"""How the arm's joints move to a goal: synchronised, every joint arriving when the slowest one does.

A Dynamixel in joint mode runs toward Goal Position at its Moving Speed (addr 32, e-manual MX-28 2.4.22 /
AX-12A 3.4.24) and stops there; Protocol 1.0 servos have no acceleration profile. Given one speed bound
per joint, the slowest joint needs T = max_j |d_j| / bound_j; each joint is then given v_j = |d_j| / T, so
all four arrive together and the joint-space path is the straight line q(s) = a + s (b - a). The register
holds whole speed units (0.114 rpm MX-28, 0.111 rpm AX-12A), at least 1 (0 means "no speed control", full
speed) and no faster than the servo's no-load speed, so each joint really runs at its speed rounded to a
unit; the path is the line up to that rounding.

One model for every user: the lower computer's move_to (firmware/core/controller.cpp), the direct bus
backend (robots/dynamixel), the simulator's servos (robots/sim/servo.py) and the keep-out check along a
motion (control/keepout.py).
"""

from __future__ import annotations

import math

import numpy as np

from palmpick.arm.model import ArmModel


def speed_bounds(arm: ArmModel, speed_deg_s: float | None) -> np.ndarray:
    """Per-joint bound: the requested speed, never above the servo's no-load speed (None or <= 0: the top)."""
    top = arm.max_speed_deg_s
    if speed_deg_s is None or not math.isfinite(speed_deg_s) or speed_deg_s <= 0:
        return top.copy()
    return np.minimum(top, float(speed_deg_s))


def synchronised_speeds(start_deg, goal_deg, bounds_deg_s) -> np.ndarray:
    """v_j = |d_j| / T with T = max_j |d_j| / bound_j: all joints arrive together, none above its bound."""
    d = np.abs(np.asarray(goal_deg, dtype=float) - np.asarray(start_deg, dtype=float))
    b = np.broadcast_to(np.asarray(bounds_deg_s, dtype=float), d.shape)
    t = float(np.max(d / b))
    return d / t if t > 0 else np.zeros_like(d)


def speed_values(arm: ArmModel, speeds_deg_s) -> list[int]:
    """The Moving Speed register values for these joint speeds (rounded to a unit, 1 .. max value)."""
    return [j.servo.speed_to_value(float(v)) for j, v in zip(arm.joints, speeds_deg_s, strict=True)]


def run_speeds(arm: ArmModel, values) -> np.ndarray:
    """The speed each servo runs at for its register value: the value's speed, capped at the no-load one."""
    v = np.array([j.servo.value_to_speed(int(x)) for j, x in zip(arm.joints, values, strict=True)])
    return np.minimum(v, arm.max_speed_deg_s)


def servo_speeds(arm: ArmModel, start_deg, goal_deg, speed_deg_s: float | None) -> np.ndarray:
    """The speeds the four servos run a move at: synchronised under the bound, then as the register holds."""
    v = synchronised_speeds(start_deg, goal_deg, speed_bounds(arm, speed_deg_s))
    return run_speeds(arm, speed_values(arm, v))


def move_time(start_deg, goal_deg, speeds_deg_s) -> float:
    """When the last joint arrives, each running at its own speed."""
    d = np.abs(np.asarray(goal_deg, dtype=float) - np.asarray(start_deg, dtype=float))
    v = np.asarray(speeds_deg_s, dtype=float)
    moving = d > 0
    if not np.any(moving):
        return 0.0
    return float(np.max(d[moving] / v[moving]))


def positions(start_deg, goal_deg, speeds_deg_s, t_s) -> np.ndarray:
    """The joints at times t_s (scalar -> (4,), (K,) -> (K, 4)): each at its speed until its own goal."""
    a = np.asarray(start_deg, dtype=float)
    d = np.asarray(goal_deg, dtype=float) - a
    t = np.asarray(t_s, dtype=float)
    travelled = np.minimum(np.abs(d), np.asarray(speeds_deg_s, dtype=float) * t[..., None])
    return a + np.sign(d) * travelled


def path(start_deg, goal_deg, speeds_deg_s, step_deg: float) -> np.ndarray:
    """The move as poses at most step_deg apart on every joint, both ends included."""
    a = np.asarray(start_deg, dtype=float)
    b = np.asarray(goal_deg, dtype=float)
    v = np.asarray(speeds_deg_s, dtype=float)
    t_end = move_time(a, b, v)
    vmax = float(np.max(np.where(np.abs(b - a) > 0, v, 0.0)))
    if t_end <= 0 or vmax <= 0:
        return np.stack([a, b])
    n = max(1, math.ceil(t_end * vmax / step_deg))
    out = positions(a, b, v, np.linspace(0.0, t_end, n + 1))
    out[-1] = b
    return out
