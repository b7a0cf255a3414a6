"""The pick phase machine and its knife interlock; the [pick] config section."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from palmpick.control.pick import PickRunner
from palmpick.control.pick_config import PickSequence
from palmpick.errors import ConfigError

HOLD = (101.0, 65.0, -89.0, 24.0)
READY = (90.0, 63.16, -115.36, 52.21)


class Arm:
    """A joint-space arm that moves toward its goal at a fixed speed (the runner only sees its feedback)."""

    def __init__(self, q, speed=90.0):
        self.q = np.asarray(q, dtype=float)
        self.speed = speed

    def follow(self, goal, dt):
        if goal is not None:
            d = np.asarray(goal) - self.q
            self.q = self.q + np.clip(d, -self.speed * dt, self.speed * dt)
        return self.q


def run(seq: PickSequence, dt=0.002, until="done", stop_at=None):
    r = PickRunner(seq)
    arm = Arm(HOLD)
    r.start(0.0, HOLD, READY)
    t, log = 0.0, []
    while r.running and t < 60:
        out = r.step(t, arm.q)
        log.append((t, out))
        arm.follow(out.joint_goal, dt)
        t += dt
        if stop_at is not None and t >= stop_at:
            r.stop(t)
    return r, log, arm


def test_paper_config_pick_section(config):
    p = config.pick
    assert 500 <= p.gripper_open_us <= 2500 and 500 <= p.gripper_closed_us <= 2500
    assert p.cut_ms <= p.knife_max_on_ms
    assert config.arm.within_limits(p.drop_pose_deg)
    assert p.ready_rule == "box_centre"


def test_config_errors_name_the_field():
    with pytest.raises(ConfigError, match=r"pick.gripper_open_us"):
        PickSequence.from_dict({"gripper_open_us": 300})
    with pytest.raises(ConfigError, match=r"pick.cut_ms"):
        PickSequence.from_dict({"cut_ms": 2000, "knife_max_on_ms": 1000})
    with pytest.raises(ConfigError, match=r"pick.ready_pose_deg"):
        PickSequence.from_dict({"ready_rule": "pose"})
    with pytest.raises(ConfigError, match=r"pick.drop_pose_deg"):
        PickSequence.from_dict({"drop_pose_deg": [1, 2, 3]})


def test_drop_pose_outside_the_limits_is_refused(config):
    seq = PickSequence.from_dict({"drop_pose_deg": [10, 21.7, 20.0, 98.3]})
    with pytest.raises(ConfigError, match=r"pick.drop_pose_deg"):
        seq.check_against(config.arm)


def test_phases_in_order_with_their_times(config):
    seq = config.pick
    r, log, arm = run(seq)
    phases = [p for _, o in log for p in [o.phase]]
    order = [p for i, p in enumerate(phases) if i == 0 or phases[i - 1] != p]
    assert order == ["closing", "cutting", "twisting", "carrying", "releasing", "returning", "done"]
    assert r.phase == "done" and r.picks_done == 1
    start = {p: next(t for t, o in log if o.phase == p) for p in order[:-1]}
    assert start["cutting"] == pytest.approx(seq.close_ms / 1000, abs=0.003)
    assert start["twisting"] - start["cutting"] == pytest.approx(seq.cut_ms / 1000, abs=0.003)
    assert start["carrying"] - start["twisting"] == pytest.approx(seq.twist_ms / 1000, abs=0.003)
    # carrying ends at the drop pose, returning at the ready pose
    release = next(o for t, o in log if o.phase == "releasing")
    assert release.joint_goal == seq.drop_pose_deg
    assert np.allclose(arm.q, READY, atol=seq.arrive_tol_deg)


def test_knife_only_while_closed_and_within_its_on_time(config):
    seq = config.pick
    r, log, _ = run(seq)
    on = [(t, o) for t, o in log if o.knife_on]
    assert on, "the knife never ran"
    assert all(o.phase == "cutting" and o.gripper_us == seq.gripper_closed_us for _, o in on)
    assert on[-1][0] - on[0][0] <= seq.knife_max_on_ms / 1000
    assert not any(o.knife_on for t, o in log if o.phase == "closing")


def test_stop_switches_the_knife_off_and_aborts(config):
    r, log, _ = run(config.pick, stop_at=0.5)  # during cutting (close 0.4 s)
    assert r.phase == "aborted" and r.error == "stop"
    out = r.step(0.6, HOLD)
    assert not out.knife_on
    assert r.knife_on_s(0.6) <= 0.11


def test_no_second_pick_while_one_runs(config):
    r = PickRunner(config.pick)
    r.start(0.0, HOLD, READY)
    with pytest.raises(RuntimeError, match="already running"):
        r.start(0.1, HOLD, READY)


def test_carry_timeout_aborts(config):
    seq = dataclasses.replace(config.pick, move_timeout_ms=300)
    r = PickRunner(seq)
    r.start(0.0, HOLD, READY)
    t = 0.0
    while r.running and t < 20:
        r.step(t, HOLD)  # the arm never moves
        t += 0.01
    assert r.phase == "aborted" and r.error == "carry_timeout"
    # the carrying phase (after close, cut and twist) gave up after move_timeout_ms, as the firmware does
    start = (seq.close_ms + seq.cut_ms + seq.twist_ms) / 1000
    assert t == pytest.approx(start + seq.move_timeout_ms / 1000, abs=0.03)


def test_carry_goes_through_the_via_pose(config):
    seq = config.pick
    _, log, _ = run(seq)
    goals = [o.joint_goal for _, o in log if o.phase == "carrying"]
    distinct = list(dict.fromkeys(goals))
    v = seq.carry_via_deg
    assert distinct == [(HOLD[0], *v), (seq.drop_pose_deg[0], *v), seq.drop_pose_deg]


def test_the_planned_path_is_the_path_the_pick_commands(config):
    # the host checks planned_path() against the keep-out volumes before it allows a pick: it must be every
    # goal the phase machine then sends, in order (from the hold, through the carry, the drop, the return)
    seq = config.pick
    _, log, _ = run(seq)
    goals = [o.joint_goal for _, o in log if o.joint_goal is not None]
    executed = [g for i, g in enumerate(goals) if i == 0 or goals[i - 1] != g]
    planned = PickRunner(seq).planned_path(HOLD, READY)
    # the plan passes the drop's via pose twice (down to the basket and back up); the run holds at the drop
    # through releasing, so its consecutive duplicates collapse the same way
    assert executed == [p for i, p in enumerate(planned) if i == 0 or planned[i - 1] != p]
    assert len(executed) == 7 and executed[0] == HOLD and executed[-1] == READY
