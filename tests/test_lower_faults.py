"""Faults on the wire between the host and the firmware emulator: byte errors, dropped lines, a pulled
cable, a host that falls silent. No corrupted command is ever executed; the link recovers."""

from __future__ import annotations

import numpy as np
import pytest

from palmpick.link.codec import LinkError
from palmpick.robots.lower import LowerRobot
from palmpick.robots.lower.emulator import start_emulator
from tests._wait import until
from tests.lower_fixtures import quick_config


def _sweep(cfg, n):
    lim = cfg.arm.limits_deg
    mid, amp = lim.mean(axis=1), (lim[:, 1] - lim[:, 0]) * 0.2
    return [tuple(mid + amp * np.sin(2 * np.pi * i / 97)) for i in range(n)]


def _run_with_faults(tmp_path, byte_error_rate, drop_line_rate, n, seed, retries):
    cfg = quick_config()
    log = tmp_path / "exec.log"
    with start_emulator(
        cfg, exec_log=str(log), byte_error_rate=byte_error_rate, drop_line_rate=drop_line_rate, seed=seed
    ) as emu:
        robot = LowerRobot(emu.port, cfg, retries=retries, timeout_s=0.1)
        sent: list[bytes] = []
        robot.link.on_send = sent.append  # every line the host puts on the wire
        robot.connect()
        acks = [robot.command_joints(q, 60.0) for q in _sweep(cfg, n)]
        stats = emu.stats()
        final = [s[2] for s in stats["servos"]]  # the goal registers after the last command
        robot.close()
    executed = [ln for ln in log.read_text().splitlines() if ln]
    sent_set = {s.decode("ascii").rstrip("\n") for s in sent}
    return cfg, acks, final, stats, robot.link.stats, executed, sent_set


# At 5e-3 per byte both ways and 3 % dropped lines a round trip fails ~36 % of the time: 15 retries make a
# command that never gets through a 1e-7 event.
@pytest.mark.parametrize(
    "byte_error_rate, drop_line_rate, seed, retries", [(1e-3, 0.01, 1, 8), (5e-3, 0.03, 2, 15)]
)
def test_no_corrupted_command_is_executed_and_every_command_gets_through(
    tmp_path, byte_error_rate, drop_line_rate, seed, retries
):
    n = 400
    cfg, acks, final, emu_stats, link_stats, executed, sent = _run_with_faults(
        tmp_path, byte_error_rate, drop_line_rate, n, seed, retries
    )
    assert len(acks) == n  # each command acknowledged (after retries)
    assert emu_stats["corrupted_bytes"] > 0 and emu_stats["dropped_lines"] > 0  # the faults did happen
    assert link_stats.retransmits > 0
    assert emu_stats["bad_lines"] > 0  # the board saw corrupted lines and refused them
    # every line the firmware executed is byte for byte a line the host sent
    assert all(line in sent for line in executed)
    # and each command ran at most once (retransmissions were answered from the board's cache)
    controls = [ln for ln in executed if ln.startswith("c ")]
    assert len(controls) == len(set(controls)) == n
    assert all(np.all(np.isfinite(a.joints_deg)) for a in acks)
    # the servos' goals are the last target, tick for tick
    assert final == cfg.arm.to_ticks(_sweep(cfg, n)[-1])


def test_a_pulled_cable_holds_the_arm_and_the_link_recovers(tmp_path):
    cfg = quick_config()
    link = str(tmp_path / "ttyPALMPICK")
    with start_emulator(cfg, link=link) as emu:
        robot = LowerRobot(link, cfg, reconnect_s=3.0)
        robot.connect()
        q = np.array(robot.state().joints_deg)
        robot.command_joints(tuple(q + np.array([40.0, 0, 0, 0])), 20.0)  # a 2 s move
        emu.control("unplug 800")  # longer than the 500 ms watchdog
        s = emu.stats()  # answered after the unplug line: the cable is out
        assert not s["plugged"] and not s["holding"]
        # the board holds the arm on its own (watched on the emulator's stdin; the host sends nothing)
        assert until(lambda: emu.stats()["holding"], timeout=30.0, period=0.01)
        assert emu.stats()["watchdog_holds"] == 1
        st = robot.state()  # the host notices, waits for the device to come back (reconnect_s), carries on
        assert robot.link.stats.reconnects == 1
        assert "watchdog_hold" in st.errors
        waist = st.joints_deg[0]
        assert q[0] + 1 < waist < q[0] + 39  # it stopped part-way: moved, and short of the target
        robot.command_joints(tuple(q), 60.0)  # and takes commands again
        assert "watchdog_hold" not in robot.state().errors
        robot.close()


def test_a_device_that_never_comes_back_is_an_error_not_a_hang(tmp_path):
    cfg = quick_config()
    link = str(tmp_path / "ttyPALMPICK")
    with start_emulator(cfg, link=link) as emu:
        robot = LowerRobot(link, cfg, reconnect_s=0.5)
        robot.connect()
        emu.control("unplug 60000")
        assert not emu.stats()["plugged"]
        # reconnect_s = 0.5 bounds the wait in the link's own code: an error, not a hang
        with pytest.raises(LinkError, match="did not come back within 0.5 s"):
            robot.state()
        assert robot.link.stats.reconnects == 0
        robot.close()


def test_a_pick_start_is_not_resent_after_a_reconnect(tmp_path):
    """'d' must not run twice: if the link drops while it is in flight, the host asks instead of resending."""
    from palmpick.link.transport import LinkLost

    cfg = quick_config()
    link = str(tmp_path / "ttyPALMPICK")
    log = tmp_path / "exec.log"
    with start_emulator(cfg, link=link, exec_log=str(log)) as emu:
        robot = LowerRobot(link, cfg, reconnect_s=3.0, timeout_s=0.05)
        robot.connect()
        emu.control("unplug 300")
        assert not emu.stats()["plugged"]
        with pytest.raises(LinkLost):
            robot.start_pick()
        st = robot.state()  # after the reconnect: the board never saw the 'd'
        assert st.pick_phase == "idle"
        assert not any(ln.startswith("d ") for ln in log.read_text().splitlines())
        robot.close()


def test_a_board_that_rebooted_gets_its_parameters_again(tmp_path):
    """The board loses power (new emulator process on the same device path): the host reconnects, the board
    refuses motion until it has parameters again, the host sends them, and the command then runs once."""
    cfg = quick_config()
    link = str(tmp_path / "ttyPALMPICK")
    first = start_emulator(cfg, link=link)
    robot = LowerRobot(link, cfg, reconnect_s=5.0)
    robot.connect()
    q = np.array(robot.state().joints_deg)
    first.stop()  # power gone: the device node disappears with the process
    log = tmp_path / "after.log"
    second = start_emulator(cfg, link=link, exec_log=str(log))
    try:
        ack = robot.command_joints(tuple(q + np.array([5.0, 0, 0, 0])), 30.0)
        assert ack.error_bits == (0, 0, 0, 0)
        lines = [ln for ln in log.read_text().splitlines() if ln]
        assert [ln[0] for ln in lines] == ["p"] * 6 + ["c"]  # parameters first, then the command, once
        assert robot.link.stats.reconnects == 1
        assert "params_set" in robot.link.request("s").flag_names
    finally:
        robot.close()
        second.stop()
