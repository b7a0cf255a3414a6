"""LowerRobot against the firmware emulator over a real pty: the board's own core, emulated servos."""

from __future__ import annotations

import time

import numpy as np
import pytest

from palmpick.errors import DeviceNotFound
from palmpick.link.codec import Refused
from palmpick.robots.base import PICK_PHASES, Robot
from palmpick.robots.lower import LowerRobot, open_lower
from palmpick.robots.lower.robot import ConfigMismatch
from tests.lower_fixtures import emulator, executed, operator_reset, quick_cfg, quick_config  # noqa: F401


@pytest.fixture
def robot(emulator, quick_cfg):  # noqa: F811
    r = open_lower(emulator.port, quick_cfg)
    assert r.connect().stopped  # the board boots stopped
    operator_reset(r)  # the operator's explicit Reset before any motion
    yield r
    r.close()


def test_connect_checks_protocol_and_config_hash(emulator, quick_cfg, robot):  # noqa: F811
    assert isinstance(robot, Robot)
    assert robot.firmware["proto"] == "1" and robot.firmware["fw"] == "0.1.0"
    st = robot.state()
    assert st.pick_phase == "idle"
    # the emulator's servos start at their centre tick: servo 0 deg everywhere = the zero pose
    np.testing.assert_allclose(st.joints_deg, quick_cfg.arm.zero_pose_deg, atol=0.1)
    # every parameter line was executed by the firmware, then the operator's reset, nothing else yet
    assert [ln[0] for ln in executed(emulator)] == ["p"] * 6 + ["u"]


def test_a_board_with_another_parameter_table_is_refused(emulator, quick_cfg, monkeypatch):  # noqa: F811
    r = LowerRobot(emulator.port, quick_cfg)
    r.expected_hash ^= 1  # as if this palmpick's table differed from the firmware's
    r.link.open()
    with pytest.raises(ConfigMismatch, match="hash"):
        r.connect()
    r.close()


def test_missing_port_is_named():
    with pytest.raises(DeviceNotFound, match="/dev/ttyNOPE"):
        open_lower("/dev/ttyNOPE", quick_config())


def test_command_moves_at_the_commanded_speed(emulator, robot, quick_cfg):  # noqa: F811
    start = np.array(robot.state().joints_deg)
    target = start + np.array([20.0, -15.0, -30.0, 10.0])
    ack = robot.command_joints(tuple(target), 60.0)
    assert ack.error_bits == (0, 0, 0, 0)
    np.testing.assert_allclose(ack.joints_deg, start, atol=1.0)  # present positions, at the start
    samples = []  # (time before the status request, time after, positions read in between)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 1.2:
        before = time.monotonic()
        q = np.array(robot.state().joints_deg)
        samples.append((before, time.monotonic(), q))
        time.sleep(0.02)
    final = samples[-1][2]
    np.testing.assert_allclose(final, target, atol=0.35)  # within a tick or so (AX-12A: 0.29 deg)
    # never faster than 60 deg/s on any joint: two reads lie at most (b.after - a.before) apart; plus one
    # tick of quantisation (AX-12A 0.29 deg)
    for (a0, _a1, qa), (_b0, b1, qb) in zip(samples, samples[1:], strict=False):
        assert np.all(np.abs(qb - qa) <= 60.0 * (b1 - a0) + 0.3)
    # the largest move (30 deg) takes 0.5 s at 60 deg/s: all joints arrive together, not before
    still_moving = [a1 for _a0, a1, q in samples if np.max(np.abs(q - target)) > 0.5]
    assert still_moving[-1] - t0 > 0.4


@pytest.mark.parametrize(
    "joints, speed, match",
    [
        ((90.0, 90.0, 10.0, 0.0), 60.0, "outside"),  # elbow above 0 (eq. 21)
        ((float("nan"), 90.0, 0.0, 0.0), 60.0, "finite"),
        ((90.0, 90.0, 0.0), 60.0, "4 finite"),
        ((90.0, 90.0, 0.0, 0.0), -1.0, "speed"),
    ],
)
def test_bad_targets_are_refused_and_move_nothing(emulator, robot, joints, speed, match):  # noqa: F811
    before = emulator.stats()["servos"]
    n_exec = len(executed(emulator))
    with pytest.raises(ValueError, match=match):
        robot.command_joints(joints, speed)
    assert len(executed(emulator)) == n_exec
    assert [s[2] for s in emulator.stats()["servos"]] == [s[2] for s in before]  # goal registers unchanged


def test_the_board_refuses_out_of_range_even_if_the_host_did_not_check(emulator, robot):  # noqa: F811
    goals = [s[2] for s in emulator.stats()["servos"]]
    with pytest.raises(Refused) as exc:
        robot.link.request("c", (0, 0, 500, 0, 6000))  # servo 3 at +5 deg: beyond the elbow's limit 0
    assert (exc.value.code, exc.value.detail) == ("range", "3")
    assert [s[2] for s in emulator.stats()["servos"]] == goals


def test_pick_runs_every_phase_and_the_knife_only_with_the_gripper_closed(emulator, robot, quick_cfg):  # noqa: F811
    # phases long enough (300 ms) for a status poll to see each one on a loaded machine
    longer = {"t_close": 300, "t_twist": 300, "t_release": 300}
    robot.link.request("p", pairs=longer)
    robot.params.update(longer)
    ready = tuple(np.array(robot.state().joints_deg) + np.array([5.0, 0, -5.0, 0]))
    robot.command_joints(ready, 90.0)
    time.sleep(0.3)
    robot.start_pick(return_deg=ready)
    phases = []
    t0 = time.monotonic()
    while time.monotonic() - t0 < 15:
        st = robot.state()
        if not phases or phases[-1] != st.pick_phase:
            phases.append(st.pick_phase)
        if st.pick_phase in ("done", "aborted"):
            break
        time.sleep(0.005)
    assert phases[-1] == "done", phases
    order = [p for p in phases if p in PICK_PHASES]
    expected = ["closing", "cutting", "twisting", "carrying", "releasing", "returning", "done"]
    assert [p for p in expected if p in order] == expected  # each seen, in order
    assert [p for p in order if p in expected] == sorted(set(order) & set(expected), key=expected.index)
    st = robot.state()
    assert st.picks_done == 1 and not st.knife_on
    np.testing.assert_allclose(st.joints_deg, ready, atol=1.2)  # back to the pose the host named
    s = emulator.stats()
    assert s["knife_switch_ons"] == 1
    assert s["gripper_us_at_knife_on"] == quick_cfg.pick.gripper_closed_us
    assert quick_cfg.pick.cut_ms - 5 <= s["knife_max_on_ms"] <= quick_cfg.pick.knife_max_on_ms
    assert robot.harvest_reports[-1].code == "done"


def test_stop_during_the_cut_kills_the_knife_first(emulator, robot):  # noqa: F811
    robot.link.request("p", pairs={"t_cut": 250})  # a longer cut to stop in (within knife_max 300)
    robot.params["t_cut"] = 250
    robot.start_pick()
    t0 = time.monotonic()
    while not robot.state().knife_on:
        assert time.monotonic() - t0 < 3
    robot.stop()
    assert not emulator.stats()["knife_on"]
    st = robot.state()
    assert st.pick_phase == "aborted" and not st.knife_on
    assert robot.harvest_reports[-1].detail == "stop"


def test_watchdog_holds_when_the_host_falls_silent(emulator, robot):  # noqa: F811
    q = np.array(robot.state().joints_deg)
    robot.command_joints(tuple(q + np.array([60.0, 0, 0, 0])), 20.0)  # a 3 s move
    t0 = time.monotonic()
    while not emulator.stats()["holding"]:
        assert time.monotonic() - t0 < 2.0
        time.sleep(0.01)
    held_after = time.monotonic() - t0
    assert 0.45 <= held_after < 1.5  # wdt_ms = 500: never early (the upper bound only catches "never")
    s1 = emulator.stats()["servos"]
    time.sleep(0.3)
    s2 = emulator.stats()["servos"]
    assert s1[0][1] == s2[0][1]  # the waist no longer moves
    assert abs(s2[0][1] - s2[0][2]) <= 2  # its goal is where it stopped
    assert "watchdog_hold" in robot.state().errors


def test_overload_holds_and_refuses_motion_until_it_clears(emulator, robot):  # noqa: F811
    emulator.control("overload 2")
    time.sleep(0.05)
    st = robot.state()
    assert "servo_fault" in st.errors
    assert st.servos[1].error_bits == 0x20
    with pytest.raises(Refused, match="fault"):
        robot.command_joints(st.joints_deg, 30.0)
    with pytest.raises(Refused, match="fault"):
        robot.start_pick()
    emulator.control("clear 2")
    time.sleep(0.05)
    assert "servo_fault" not in robot.state().errors
    robot.command_joints(st.joints_deg, 30.0)


def test_status_reports_each_moving_joint(emulator, robot):  # noqa: F811
    q = np.array(robot.state().joints_deg)
    robot.command_joints(tuple(q + np.array([0.0, 0.0, -20.0, 0.0])), 20.0)  # only the elbow moves, 1 s
    time.sleep(0.2)
    st = robot.state()
    assert [s.moving for s in st.servos] == [False, False, True, False]
    time.sleep(1.2)
    robot.state()
    assert not any(s.moving for s in robot.state().servos)
