"""The latching stop on the lower computer, through the firmware emulator on a real pty (docs/protocol.md,
"The stop latches"): every motion letter is refused at boot, after 'x' and after a reboot; only 'u' resets,
it moves nothing, and the host sends it only when asked (never on connect, reconnect or retransmission)."""

from __future__ import annotations

import numpy as np
import pytest

from palmpick.control.clock import SimClock
from palmpick.control.loop import CAUSE_BOARD_AT_CONNECT, CAUSE_BOARD_STOPPED, ControlLoop
from palmpick.control.modes import StopLatched
from palmpick.control.payloads import to_json
from palmpick.link.codec import FLAG_STOPPED, Refused
from palmpick.link.params import servo_cdeg
from palmpick.robots.base import RobotStopped
from palmpick.robots.lower import LowerRobot, open_lower
from tests.control_frames import frame
from tests.lower_fixtures import emulator, executed, quick_cfg  # noqa: F401

CENTRE = np.array([0.0, 200.0, 0.0])


class Sent:
    """Every line the host put on the wire (SerialLink.on_send), by letter."""

    def __init__(self, robot: LowerRobot) -> None:
        self.lines: list[bytes] = []
        robot.link.on_send = self.lines.append

    def letters(self) -> list[str]:
        return [ln[:1].decode() for ln in self.lines]


def motion_requests(cfg) -> list[tuple[str, tuple[int, ...]]]:
    """Every motion letter of the protocol, with and without its optional pose (all inside the limits)."""
    mid = cfg.arm.limits_deg.mean(axis=1)
    pose = tuple(servo_cdeg(cfg, mid))
    return [("c", (*pose, 3000)), ("d", ()), ("d", pose), ("z", ()), ("r", ()), ("r", pose), ("b", ())]


def goals(emu) -> list[int]:
    return [s[2] for s in emu.stats()["servos"]]  # [id, present, goal, torque] per servo


def assert_every_motion_refused(robot: LowerRobot, emu, cfg) -> int:
    before_exec = len(executed(emu))
    before_goals = goals(emu)
    n = 0
    for letter, args in motion_requests(cfg):
        with pytest.raises(Refused) as exc:
            robot.link.request(letter, args)
        assert (exc.value.code, exc.value.detail) == ("stopped", None), (letter, args)
        n += 1
    assert len(executed(emu)) == before_exec  # none of them ran
    assert goals(emu) == before_goals  # and no goal register changed
    assert robot.link.request("s").flags & FLAG_STOPPED
    return n


def test_every_motion_letter_is_refused_at_boot_after_x_and_after_a_reboot(emulator, quick_cfg):  # noqa: F811
    robot = open_lower(emulator.port, quick_cfg)
    sent = Sent(robot)
    try:
        st = robot.connect()
        assert st.stopped  # the board boots stopped
        refused = assert_every_motion_refused(robot, emulator, quick_cfg)
        # the operator's reset: then motion runs
        robot.reset_stop()
        assert not robot.state().stopped
        robot.link.request("z")
        assert executed(emulator)[-1].startswith("z ")
        robot.stop()
        assert robot.state().stopped
        refused += assert_every_motion_refused(robot, emulator, quick_cfg)
        robot.reset_stop()
        assert not robot.state().stopped
        # the board reboots (a processor reset): stopped again; the host re-sends the parameters it lost,
        # never a reset
        emulator.control("reboot")
        assert emulator.stats()["stopped"] is True  # answered by the new board: the reboot has happened
        with pytest.raises(RobotStopped, match="latched"):
            robot.zero()
        refused += assert_every_motion_refused(robot, emulator, quick_cfg)
        print(f"motion lines refused: {refused}")
        assert refused == 3 * len(motion_requests(quick_cfg))
        # 'u' went out exactly twice, for the two explicit resets
        assert sent.letters().count("u") == 2
    finally:
        robot.close()


def test_reset_sends_one_line_and_moves_nothing(emulator, quick_cfg):  # noqa: F811
    robot = open_lower(emulator.port, quick_cfg)
    sent = Sent(robot)
    try:
        robot.connect()
        before = goals(emulator)
        n_exec = len(executed(emulator))
        robot.reset_stop()
        assert goals(emulator) == before  # no goal written
        ran = executed(emulator)[n_exec:]
        assert [ln[0] for ln in ran] == ["u"]
        assert sent.letters().count("u") == 1
        assert robot.link.stats.retransmits == 0
    finally:
        robot.close()


def test_a_reconnect_never_resets_the_stop(emulator, quick_cfg):  # noqa: F811
    robot = LowerRobot(emulator.link_path, quick_cfg, reconnect_s=3.0)
    sent = Sent(robot)
    try:
        robot.connect()
        emulator.control("unplug 200")
        st = robot.state()  # rides over the reconnect
        assert robot.link.stats.reconnects >= 1
        assert st.stopped
        with pytest.raises(RobotStopped):
            robot.zero()
        assert "u" not in sent.letters()
    finally:
        robot.close()


def test_the_loop_stays_stopped_against_a_fresh_board_until_the_operator_resets(emulator, quick_cfg):  # noqa: F811
    robot = open_lower(emulator.port, quick_cfg)
    sent = Sent(robot)
    clock = SimClock()  # the loop's clock, stepped by the test
    loop = ControlLoop(quick_cfg, robot, clock, wait=lambda s: clock.advance_to(clock.now_s() + s))
    stops: list[dict] = []
    loop.bus.subscribe(
        lambda topic, t_us, payload: stops.append(to_json(payload)) if topic == "stop" else None
    )
    try:
        loop.start()
        assert loop.modes.mode == "stopped" and loop.stop_cause == CAUSE_BOARD_AT_CONNECT
        assert stops[-1] == {"latched": True, "cause": CAUSE_BOARD_AT_CONNECT}
        for k in range(5):
            clock.advance_to(clock.now_s() + 0.01)
            assert loop.on_frame(frame(int(1e9 + k * 1e4), CENTRE, 0.0, fid=k)) is None
        with pytest.raises(StopLatched, match=CAUSE_BOARD_AT_CONNECT):
            loop.set_mode("ready")
        with pytest.raises(StopLatched):
            loop.set_collaborative(True)
        assert not [ln for ln in executed(emulator) if ln[0] in "cdzrbu"]
        q0 = np.array(robot.state().joints_deg)
        assert loop.reset(by="test operator") == CAUSE_BOARD_AT_CONNECT
        assert stops[-1] == {"latched": False, "cleared": CAUSE_BOARD_AT_CONNECT, "by": "test operator"}
        assert loop.modes.mode == "idle" and not loop.modes.collaborative
        for k in range(5, 10):
            clock.advance_to(clock.now_s() + 0.01)
            assert loop.on_frame(frame(int(1e9 + k * 1e4), CENTRE, 0.0, fid=k)) is None  # idle: held
        np.testing.assert_allclose(robot.state().joints_deg, q0, atol=0.05)
        assert [ln[0] for ln in executed(emulator) if ln[0] in "cdzrbu"] == ["u"]
        loop.set_mode("ready")
        clock.advance_to(clock.now_s() + 0.01)
        assert loop.on_frame(frame(int(1e9 + 11e4), CENTRE, 0.0, fid=11)) is not None
        assert executed(emulator)[-1].startswith("c ")
        # the board reboots under the running loop: it stops with it, and nothing resets it
        emulator.control("reboot")
        for k in range(12, 16):
            clock.advance_to(clock.now_s() + 0.01)
            loop.on_frame(frame(int(1e9 + k * 1e4), CENTRE, 0.0, fid=k))
        assert loop.modes.mode == "stopped" and loop.stop_cause == CAUSE_BOARD_STOPPED
        assert sent.letters().count("u") == 1
        assert robot.state().stopped
    finally:
        robot.close()
