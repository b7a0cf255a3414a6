"""LowerRobot against the firmware emulator over a real pty: the board's own core, emulated servos."""

from __future__ import annotations

import time

import numpy as np
import pytest

from palmpick.errors import DeviceNotFound
from palmpick.link.codec import FLAG_HOLD, Refused
from palmpick.link.params import servo_cdeg
from palmpick.robots.base import PICK_PHASES
from palmpick.robots.lower import LowerRobot, open_lower
from palmpick.robots.lower.robot import ConfigMismatch
from tests._wait import until
from tests.lower_fixtures import emulator, executed, first, operator_reset, quick_cfg, quick_config  # noqa: F401
from tests.robot_protocol import assert_is_a_robot


@pytest.fixture
def robot(emulator, quick_cfg):  # noqa: F811
    r = open_lower(emulator.port, quick_cfg)
    assert r.connect().stopped  # the board boots stopped
    operator_reset(r)  # the operator's explicit Reset before any motion
    yield r
    r.close()


def test_connect_checks_protocol_and_config_hash(emulator, quick_cfg, robot):  # noqa: F811
    assert_is_a_robot(robot)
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


def test_command_moves_at_the_commanded_speed(emulator, robot, quick_cfg, record_property):  # noqa: F811
    start = np.array(robot.state().joints_deg)
    travel = np.array([20.0, -15.0, -30.0, 10.0])
    target = start + travel
    ack = robot.command_joints(tuple(target), 30.0)  # the largest move, 30 deg: about 1 s
    assert ack.error_bits == (0, 0, 0, 0)
    np.testing.assert_allclose(ack.joints_deg, start, atol=1.0)  # present positions, at the start
    samples = []  # (time before the status request, time after, positions read in between)

    def arrived():
        before = time.monotonic()
        q = np.array(robot.state().joints_deg)
        samples.append((before, time.monotonic(), q))
        return np.max(np.abs(q - target)) <= 0.35  # within a tick or so (AX-12A: 0.29 deg)

    assert until(arrived, timeout=30.0, period=0.0), samples[-1][2]
    # never faster than 30 deg/s on any joint: two reads lie at most (b.after - a.before) apart (however
    # long the host was held up, that only widens the bound); plus one tick of quantisation (AX-12A 0.29)
    for (a0, _a1, qa), (_b0, b1, qb) in zip(samples, samples[1:], strict=False):
        assert np.all(np.abs(qb - qa) <= 30.0 * (b1 - a0) + 0.3)
    # all joints arrive together (each joint's speed is its share of the largest move): at every read on
    # the way, each joint has covered the same fraction of its travel, to a tick of its servo and the
    # Moving Speed unit's rounding (0.114 rpm in ~10 deg/s: 3 %)
    fractions = np.array([(q - start) / travel for _b, _a, q in samples])
    tick = np.array([360 / 4096] * 3 + [300 / 1024])
    on_the_way = [f for f in fractions if 0.1 < f.mean() < 0.9]
    assert len(on_the_way) >= 3, f"only {len(on_the_way)} of {len(samples)} reads were taken on the way"
    spread = max(float(np.ptp(f)) for f in on_the_way)
    record_property("reads_on_the_way", len(on_the_way))
    record_property("largest_fraction_spread", round(spread, 4))
    assert spread <= 0.04 + float(np.max(tick / np.abs(travel))), spread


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
    assert until(lambda: np.max(np.abs(np.array(robot.state().joints_deg) - ready)) <= 0.35)
    robot.start_pick(return_deg=ready)
    phases = []

    def ended():
        st = robot.state()
        if not phases or phases[-1] != st.pick_phase:
            phases.append(st.pick_phase)
        return st.pick_phase in ("done", "aborted")

    assert until(ended, timeout=30.0, period=0.0), phases
    assert phases[-1] == "done", phases
    # the phases a status poll saw come in the paper's order (which ones it saw depends on how often this
    # host got to poll; firmware/test/test_harvest.cpp checks every phase on a clock it drives)
    expected = ["idle", "closing", "cutting", "twisting", "carrying", "releasing", "returning", "done"]
    assert set(phases) <= set(PICK_PHASES) and set(phases) <= set(expected), phases
    assert phases == sorted(phases, key=expected.index), phases
    st = robot.state()
    assert st.picks_done == 1 and not st.knife_on
    np.testing.assert_allclose(st.joints_deg, ready, atol=1.2)  # back to the pose the host named
    s = emulator.stats()
    assert s["knife_switch_ons"] == 1
    assert s["gripper_us_at_knife_on"] == quick_cfg.pick.gripper_closed_us
    # the knife ran the whole cut (its upper bound, knife_max, is proven on a driven clock: fuzz_line and
    # test_controller.cpp; here the emulator's own real-time scheduling would decide it)
    assert s["knife_max_on_ms"] >= quick_cfg.pick.cut_ms - 5
    assert robot.harvest_reports[-1].code == "done"


def test_stop_during_the_cut_kills_the_knife_first(emulator, robot):  # noqa: F811
    # a cut of 5 s to stop in: the status poll sees the knife on however loaded this host is
    longer = {"t_cut": 5000, "knife_max": 6000}
    robot.link.request("p", pairs=longer)
    robot.params.update(longer)
    robot.start_pick()
    assert until(lambda: robot.state().knife_on, timeout=30.0, period=0.0)
    robot.stop()
    assert not emulator.stats()["knife_on"]
    st = robot.state()
    assert st.pick_phase == "aborted" and not st.knife_on
    assert robot.harvest_reports[-1].detail == "stop"


def test_watchdog_holds_when_the_host_falls_silent(emulator, robot, quick_cfg):  # noqa: F811
    q = np.array(robot.state().joints_deg)
    target = q + np.array([60.0, 0, 0, 0])
    ack_flags = robot.link.request("c", (*servo_cdeg(robot.config, target), 2000)).flags  # a 3 s move
    assert not ack_flags & FLAG_HOLD  # moving: the command released the hold
    # the host now sends nothing; the emulator's stdin (not the link) is watched until the board holds.
    # When (wdt_ms after the last line, never before) is proven on a driven clock in test_controller.cpp;
    # the real-time figure is `palmpick bench latency`'s watchdog_hold_ms.
    assert until(lambda: emulator.stats()["holding"], timeout=30.0, period=0.01)
    assert emulator.stats()["watchdog_holds"] == 1
    # held where it was: the waist's goal is its position then (not the target), and it stays there
    target_tick = quick_cfg.arm.to_ticks(tuple(target))[0]
    waist = first(lambda: emulator.stats()["servos"][0], lambda w: abs(w[1] - w[2]) <= 1, period=0.01)
    assert waist, emulator.stats()["servos"][0]
    assert abs(waist[2] - target_tick) > 50  # stopped part-way: 50 ticks = 4.4 deg short at least
    assert emulator.stats()["servos"][0][2] == waist[2]
    assert "watchdog_hold" in robot.state().errors


def test_overload_holds_and_refuses_motion_until_it_clears(emulator, robot):  # noqa: F811
    emulator.control("overload 2")
    emulator.stats()  # answered after the line before it on the emulator's stdin: the fault is in
    st = robot.state()
    assert "servo_fault" in st.errors
    assert st.servos[1].error_bits == 0x20
    with pytest.raises(Refused, match="fault"):
        robot.command_joints(st.joints_deg, 30.0)
    with pytest.raises(Refused, match="fault"):
        robot.start_pick()
    emulator.control("clear 2")
    emulator.stats()
    assert "servo_fault" not in robot.state().errors
    robot.command_joints(st.joints_deg, 30.0)


def test_status_reports_each_moving_joint(emulator, robot):  # noqa: F811
    q = np.array(robot.state().joints_deg)
    target = q + np.array([0.0, 0.0, -20.0, 0.0])
    robot.command_joints(tuple(target), 20.0)  # only the elbow moves, 1 s
    st = first(robot.state, lambda s: s.servos[2].moving)
    assert st, "the elbow never showed as moving"
    assert [s.moving for s in st.servos] == [False, False, True, False]
    st = first(robot.state, lambda s: not any(x.moving for x in s.servos), period=0.01)
    assert st, "a joint never stopped moving"
    np.testing.assert_allclose(st.joints_deg, target, atol=0.35)  # it stopped because it arrived
