"""The joint path the servos really run is the motion model's: a `c` move over a real pty to the emulated board
(the firmware's move_to), and the same move from the direct-bus backend through dynamixel-sdk to the emulated
servo bus; the servos' positions read while it runs, compared with arm/motion.py's synchronised path, the one
the keep-out check tests (and not the equal-speed one it used to assume)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from palmpick.control.keepout import KeepOut
from palmpick.robots.dynamixel import open_bus
from palmpick.robots.lower import open_lower
from palmpick.robots.lower.emulator import start_emulator
from tests.lower_fixtures import operator_reset, quick_config

DELTAS = [(36.0, -12.0, -30.0, 9.0), (-8.0, 24.0, -45.0, -30.0)]


def _snapshot(emu, arm) -> np.ndarray:
    """Every emulated servo's Present Position at one instant (the emulator's `stats` advances all servos to
    the same clock reading before it prints them), as D-H degrees."""
    by_id = {s[0]: s[1] for s in emu.stats()["servos"]}
    return np.array([j.from_ticks(by_id[j.id]) for j in arm.joints])


def _distance_to_path(q: np.ndarray, path: np.ndarray, scale=1.0) -> float:
    """min over the path's poses p of max_j |q_j - p_j| / scale_j: how far q lies from the path."""
    return float(np.min(np.max(np.abs(path - q) / scale, axis=1)))


def _equal_speed_path(a, b, n=2000) -> np.ndarray:
    """Every joint at the same speed until its own goal: the path the keep-out check used to assume."""
    d = b - a
    s = np.linspace(0.0, float(np.max(np.abs(d))), n + 1)[:, None]
    return a + np.sign(d) * np.minimum(np.abs(d), s)


@pytest.mark.parametrize("backend", ["lower", "dynamixel"])
@pytest.mark.parametrize("delta", DELTAS)
def test_the_servos_move_on_the_models_path(backend, delta):
    cfg = quick_config()
    arm = cfg.arm
    with start_emulator(cfg, servos_only=backend == "dynamixel") as emu:
        # the board (its firmware plans the speeds), or dynamixel-sdk on the bare bus (palmpick plans them)
        robot = open_lower(emu.port, cfg) if backend == "lower" else open_bus(emu.port, cfg, 50.0)
        try:
            robot.connect()
            if backend == "lower":
                operator_reset(robot)  # the board boots stopped (docs/protocol.md, "The stop latches")
            start = _snapshot(emu, arm)
            goal = start + np.array(delta)
            speed = 40.0  # the largest move (36 / 45 deg) takes about a second: many snapshots on the way
            robot.command_joints(tuple(goal), speed)
            samples = []
            while True:
                if backend == "lower":
                    robot.state()  # a line on the link now and then: the board's watchdog holds a silent host
                time.sleep(0.003)  # a few hundred snapshots a move are plenty
                q = _snapshot(emu, arm)
                samples.append(q)
                if np.max(np.abs(q - goal)) < 0.5 or len(samples) > 20000:
                    break
        finally:
            robot.close()
    assert np.max(np.abs(samples[-1] - goal)) < 0.5, f"the move never arrived: {samples[-1]} for {goal}"
    # the path the keep-out check tests (control/keepout.py), sampled finely
    keepout = KeepOut(arm, cfg.safety)
    keepout.motion_step_deg = 0.01
    path = keepout.motion_poses(start, goal, speed)
    # The emulated servos move continuously (servo_emu.cpp: position += speed x elapsed time at every update)
    # and `stats` reads them all at one instant, so the only differences from the model are of resolution:
    # Present Position is rounded to a tick (half a tick) and the goal the servo runs to is the target
    # rounded to a tick (half a tick at the end of the path), plus the model path's 0.01 deg sampling.
    ticks = np.array([j.servo.deg_per_tick for j in arm.joints])
    tol = ticks + 0.01
    worst = max(_distance_to_path(q, path, tol) for q in samples)
    moving = [q for q in samples if np.max(np.abs(q - start)) > 1.0 and np.max(np.abs(q - goal)) > 1.0]
    equal = _equal_speed_path(start, goal)
    off = max(_distance_to_path(q, equal) for q in moving)
    print(
        f"{len(samples)} snapshots ({len(moving)} mid-move); worst |servos - model| {worst:.2f} x the tolerance;"
        f" the equal-speed path {off:.2f} deg off"
    )
    assert len(moving) >= 10, "too few snapshots while the arm moved to compare paths"
    assert worst <= 1.0, f"{backend}: the servos ran off the model by {worst} tolerances (1 tick + 0.01 deg)"
    # the comparison tells the models apart: on the equal-speed path the short joints would lead by degrees
    assert off > 3.0, f"the equal-speed path is only {off:.2f} deg from the servos': the test cannot tell"
