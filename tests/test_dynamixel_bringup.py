"""Bring-up of a new arm against emulated servos at their factory settings (MX-28: 57,600 bps, AX-12A: 1 M,
500 us return delay): scan, ids, one baud, return delay 0, limits and max torque, calibration into the TOML."""

from __future__ import annotations

import json
import tomllib
from importlib import resources

import pytest

from palmpick.config import RobotConfig, load_config
from palmpick.robots.dynamixel import bringup as bu
from palmpick.robots.dynamixel import open_bus
from palmpick.robots.dynamixel.sdk_bus import BusError, SdkBus
from palmpick.robots.lower.emulator import Emulator, start_emulator
from tests.conftest import run_cli

LATENCY_MS = 50.0  # see test_dynamixel_backend.py: room for a loaded machine's scheduler


def test_scan_finds_each_servo_at_its_factory_baud():
    cfg = load_config()
    with start_emulator(cfg, servos_only=True, factory=True) as emu:
        found = bu.scan(emu.port, bauds=[1_000_000, 57_600], ids=range(0, 8), latency_ms=LATENCY_MS)
    got = sorted((f.id, f.model, f.baud, f.return_delay_us) for f in found)
    assert got == [(1, "MX-28", 57_600, 500), (2, "MX-28", 57_600, 500), (3, "MX-28", 57_600, 500),
                   (4, "AX-12A", 1_000_000, 500)]  # fmt: skip


def test_a_new_servo_gets_its_id_baud_and_return_delay():
    # one new MX-28 straight from the box: id 1, 57,600 bps, 500 us
    with Emulator(["--servo", "1:MX-28:34:250", "--servos-only"]) as emu:
        bus = SdkBus(emu.port, 57_600, LATENCY_MS)
        bu.set_id(bus, 1, 3)
        bu.set_return_delay(bus, 3, 0)
        bu.set_baud(bus, 3, 1_000_000)
        assert bus.baud == 1_000_000
        bus.close()
        assert bu.scan(emu.port, bauds=[57_600, 1_000_000], ids=range(0, 6), latency_ms=LATENCY_MS) == [
            bu.Found(3, "MX-28", 29, 1_000_000, 0)
        ]
        bus = SdkBus(emu.port, 1_000_000, LATENCY_MS)
        with pytest.raises(ValueError):
            bu.set_return_delay(bus, 3, 3)  # 2 us steps
        with pytest.raises(BusError, match="no servo with id 7"):
            bu.set_id(bus, 7, 8)
        bus.close()


def test_bring_up_the_whole_arm_then_drive_it():
    cfg = load_config()
    with start_emulator(cfg, servos_only=True, factory=True) as emu:
        report = bu.bring_up_arm(emu.port, cfg, latency_ms=LATENCY_MS)
        assert {(f["id"], f["baud"], f["return_delay_us"]) for f in report["after"]} == {
            (1, 1_000_000, 0), (2, 1_000_000, 0), (3, 1_000_000, 0), (4, 1_000_000, 0)
        }  # fmt: skip
        # angle limits from the D-H limits through the calibration: the elbow's [-150, 0] deg
        elbow = next(r for r in report["limits"] if r["joint"] == "elbow")
        j = cfg.arm.joints[2]
        assert (elbow["cw_limit"], elbow["ccw_limit"]) == (j.to_ticks(-150.0), j.to_ticks(0.0))
        bus = SdkBus(emu.port, 1_000_000, LATENCY_MS)
        table = bus.item("MX-28", "ccw_angle_limit")
        assert bus.read(3, table)[0] == j.to_ticks(0.0)
        assert bus.read(4, bus.item("AX-12A", "max_torque"))[0] == 1023
        bus.close()
        robot = open_bus(emu.port, cfg, LATENCY_MS)  # the backend now finds every joint at the config's baud
        robot.connect()
        robot.command_joints((100.0, 80.0, -10.0, 5.0), 60.0)
        robot.close()


def test_calibration_records_offsets_into_the_toml(tmp_path):
    cfg = load_config()
    text = resources.files("palmpick.configs").joinpath("paper.toml").read_text()
    with start_emulator(cfg, servos_only=True) as emu:
        bus = SdkBus(emu.port, 1_000_000, LATENCY_MS)
        # the arm is held in zero mode but the shoulder's horn sits 12 deg off and the elbow's -7 deg
        for j, servo_deg in ((cfg.arm.joints[1], 12.0), (cfg.arm.joints[2], -7.0)):
            tick = j.servo.deg_to_ticks(servo_deg)
            bus.write(j.id, bus.item(j.servo.name, "torque_enable"), 1)
            bus.write(j.id, bus.item(j.servo.name, "goal_position"), tick)
        import time

        time.sleep(0.3)
        offsets = bu.measure_offsets(bus, cfg, [90.0, 90.0, 0.0, 0.0])
        bus.close()
    assert offsets[0] == pytest.approx(90.0, abs=0.1)
    assert offsets[1] == pytest.approx(90.0 - 12.0, abs=0.1)
    assert offsets[2] == pytest.approx(7.0, abs=0.1)
    assert offsets[3] == pytest.approx(0.0, abs=0.3)
    new = bu.write_calibration(text, offsets)
    assert new.count("# eq. 21") == text.count("# eq. 21")  # comments kept
    calibrated = RobotConfig.from_dict(tomllib.loads(new))
    assert [j.offset_deg for j in calibrated.arm.joints] == offsets
    # that pose now reads as the reference: the shoulder's servo at +12 deg is D-H 90
    assert calibrated.arm.joints[1].from_servo_deg(12.0) == pytest.approx(90.0, abs=0.1)
    with pytest.raises(Exception, match="blocks"):
        bu.write_calibration(text, offsets[:3])


def test_bringup_cli_scan(tmp_path):
    cfg = load_config()
    with start_emulator(cfg, servos_only=True) as emu:
        r = run_cli("bringup", "scan", "--port", emu.port, "--ids", "1-5", "--latency-ms", "50", timeout=120)
    assert r.returncode == 0, r.stderr
    rows = [json.loads(line) for line in r.stdout.splitlines()]
    assert [(x["id"], x["model"], x["baud"]) for x in rows] == [
        (1, "MX-28", 1_000_000), (2, "MX-28", 1_000_000), (3, "MX-28", 1_000_000), (4, "AX-12A", 1_000_000)
    ]  # fmt: skip
