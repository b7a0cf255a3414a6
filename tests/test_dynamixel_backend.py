"""The direct-bus backend through dynamixel-sdk against the emulated servo bus on a pty (--servos-only)."""

from __future__ import annotations

import numpy as np
import pytest

from palmpick.errors import DeviceNotFound
from palmpick.robots.dynamixel import CannotPick, open_bus
from palmpick.robots.dynamixel.control_table import control_table
from palmpick.robots.dynamixel.sdk_bus import BusError, SdkBus
from palmpick.robots.lower.emulator import start_emulator
from tests.lower_fixtures import first, quick_config
from tests.robot_protocol import assert_is_a_robot

# The emulator answers in well under a millisecond, but on a loaded CI machine the scheduler can hold it for
# tens: a 50 ms adapter latency (a 102 ms packet timeout in the SDK) keeps that from failing a ping.
LATENCY_MS = 50.0


@pytest.fixture
def bus_emulator():
    cfg = quick_config()
    with start_emulator(cfg, servos_only=True) as emu:
        yield cfg, emu


def test_moves_reads_and_cannot_pick(bus_emulator):
    cfg, emu = bus_emulator
    robot = open_bus(emu.port, cfg, LATENCY_MS)
    assert_is_a_robot(robot)
    assert robot.capabilities.can_pick is False
    st = robot.connect()
    np.testing.assert_allclose(st.joints_deg, cfg.arm.zero_pose_deg, atol=0.1)
    assert [s.temperature_c for s in st.servos] == [35.0] * 4 and st.servos[0].voltage_v == 12.0
    target = (110.0, 80.0, -30.0, 15.0)
    ack = robot.command_joints(target, 90.0)
    assert ack.error_bits == (0, 0, 0, 0)
    # goal registers hold the target's ticks, per model (MX-28 4096 over 360 deg, AX-12A 1024 over 300)
    assert [s[2] for s in emu.stats()["servos"]] == cfg.arm.to_ticks(target)
    # the largest move, 30 deg at 90 deg/s, takes 0.33 s: read until no servo reports Moving
    st = first(robot.state, lambda s: not any(x.moving for x in s.servos), period=0.01)
    assert st, "a servo never stopped moving"
    np.testing.assert_allclose(st.joints_deg, target, atol=0.3)  # it stopped because it arrived
    with pytest.raises(CannotPick, match="lower computer"):
        robot.start_pick()
    with pytest.raises(ValueError, match="outside"):
        robot.command_joints((90.0, 90.0, 20.0, 0.0), 60.0)
    robot.close()


def test_stop_holds_where_the_arm_is(bus_emulator):
    cfg, emu = bus_emulator
    robot = open_bus(emu.port, cfg, LATENCY_MS)
    robot.connect()
    start = robot.state().joints_deg[0]
    robot.command_joints((150.0, 90.0, 0.0, 0.0), 20.0)  # 60 deg at 20 deg/s: 3 s
    assert first(robot.state, lambda s: s.joints_deg[0] > start + 5.0, period=0.01), "the waist never moved"
    robot.stop()
    # the goal is the position read a moment before: the servo reaches it and stays
    held = first(lambda: emu.stats()["servos"][0], lambda w: abs(w[1] - w[2]) <= 1, period=0.01)
    assert held, emu.stats()["servos"][0]
    assert emu.stats()["servos"][0][2] == held[2]
    # the Moving register (address 46) drops at the servo's next tick after it reached the goal: wait for it
    stopped = first(robot.state, lambda s: not s.servos[0].moving, period=0.01)
    assert stopped, "the waist never reported it stopped (Moving, address 46)"
    assert emu.stats()["servos"][0][2] == held[2]  # and its goal stayed where the stop put it
    assert start + 5.0 < robot.state().joints_deg[0] < 149.0  # stopped part-way, short of the target
    robot.close()


def test_overload_shows_in_state(bus_emulator):
    cfg, emu = bus_emulator
    robot = open_bus(emu.port, cfg, LATENCY_MS)
    robot.connect()
    emu.control("overload 3")
    emu.stats()  # answered after the line before it on the emulator's stdin: the fault is in
    st = robot.state()
    assert st.servos[2].error_bits == 0x20 and "servo_fault:elbow" in st.errors
    robot.close()


def test_config_that_does_not_match_the_bus_is_refused(bus_emulator):
    cfg, emu = bus_emulator
    import copy

    from palmpick.config import RobotConfig

    raw = copy.deepcopy(cfg.raw)
    raw["arm"]["joints"][3]["id"] = 9
    robot = open_bus(emu.port, RobotConfig.from_dict(raw), LATENCY_MS)
    with pytest.raises(BusError, match="no servo with id 9"):
        robot.connect()
    robot.close()


def test_missing_adapter_is_named():
    with pytest.raises(DeviceNotFound, match="/dev/ttyUSB9"):
        open_bus("/dev/ttyUSB9", quick_config())


def test_emulated_control_tables_match_the_python_tables():
    """Every item with a factory value, read back through the SDK from emulated servos at factory settings:
    the firmware's C++ tables and control_tables.toml say the same."""
    cfg = quick_config()
    with start_emulator(cfg, servos_only=True, factory=True) as emu:
        for j in (cfg.arm.joints[0], cfg.arm.joints[3]):  # one MX-28, the AX-12A
            bus = SdkBus(emu.port, j.servo.factory_baud, LATENCY_MS)
            table = control_table(j.servo.name)
            for item in table.values():
                if item.initial is None or item.name in ("id",):
                    continue
                value, err = bus.read(j.id, item)
                assert err == 0
                assert value == item.initial, (j.servo.name, item.name)
            bus.close()


def test_byte_errors_on_the_direct_bus_never_write_a_corrupted_goal(tmp_path):
    """1e-3 byte errors both ways on the servo bus: a corrupted instruction fails its checksum in the servo
    and is dropped, a corrupted status is asked for again. Every write a servo accepted is byte for byte one
    the host sent."""
    cfg = quick_config()
    log = tmp_path / "writes.log"
    with start_emulator(cfg, servos_only=True, byte_error_rate=1e-3, exec_log=str(log), seed=3) as emu:
        robot = open_bus(emu.port, cfg, LATENCY_MS)
        sent: set[str] = set()
        robot.bus.on_send = lambda pkt: sent.add(pkt.hex().upper())
        robot.connect()
        lim = cfg.arm.limits_deg
        failures = 0
        for i in range(300):
            q = lim.mean(axis=1) + (lim[:, 1] - lim[:, 0]) * 0.2 * np.sin(2 * np.pi * i / 50)
            try:
                robot.command_joints(tuple(q), 90.0)
            except BusError:
                failures += 1  # a status lost three times in a row: reported, never silent
        corrupted = emu.stats()["corrupted_bytes"]
        robot.close()
    writes = [ln for ln in log.read_text().splitlines() if ln]
    assert corrupted > 0
    assert len(writes) > 250
    assert all(w in sent for w in writes)
    assert robot.bus.retries > 0  # corrupted statuses were asked for again
    assert failures < 30  # and most commands got through (each failure was reported as BusError)
