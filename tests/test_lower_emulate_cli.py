"""`palmpick emulate` as a user runs it: {"port": PATH} first, servos from the robot config, real bytes."""

from __future__ import annotations

import json
import os
import re
import select
import signal
import subprocess
import sys
from importlib import resources
from pathlib import Path

import serial

from palmpick.config import load_config
from palmpick.robots.lower import LowerRobot

EXE = str(Path(sys.executable).with_name("palmpick"))


def _start(*args: str) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen([EXE, "emulate", *args], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    r, _, _ = select.select([proc.stdout], [], [], 30)
    assert r, "palmpick emulate printed nothing"
    first = json.loads(proc.stdout.readline())
    assert list(first) == ["port"]  # the contract: {"port": PATH} first
    assert os.path.exists(first["port"])
    return proc, first["port"]


def _stop(proc: subprocess.Popen) -> int:
    proc.send_signal(signal.SIGTERM)
    return proc.wait(timeout=10)


def test_emulate_serves_the_lower_computer_until_stopped():
    proc, port = _start()
    try:
        robot = LowerRobot(port, load_config())
        robot.link.open()
        st = robot.connect()
        assert st.pick_phase == "idle" and robot.firmware["proto"] == "1"
        robot.close()
    finally:
        assert _stop(proc) == 0


def test_servos_only_answers_protocol_1_bytes_for_the_configs_ids(tmp_path):
    # a robot config whose servos carry ids 11-14
    text = resources.files("palmpick.configs").joinpath("paper.toml").read_text()
    text = re.sub(r"^id = (\d)$", lambda m: f"id = 1{m.group(1)}", text, flags=re.M)
    cfg_path = tmp_path / "arm.toml"
    cfg_path.write_text(text)
    assert [j.id for j in load_config(cfg_path).arm.joints] == [11, 12, 13, 14]
    proc, port = _start("--config", str(cfg_path), "--servos-only")
    try:
        with serial.Serial(port, 1_000_000, timeout=0.3) as s:
            s.write(bytes.fromhex("FFFF0B0201F1"))  # PING id 11
            assert s.read(6) == bytes.fromhex("FFFF0B0200F2")  # status, no error
            s.write(bytes.fromhex("FFFF010201FB"))  # PING id 1: nobody
            s.write(bytes.fromhex("FFFF0E04020002E9"))  # READ model number (addr 0, 2 bytes) of id 14
            # the next bytes are the READ's status: no servo answered the PING before it
            assert s.read(8) == bytes.fromhex("FFFF0E04000C00E1")  # the AX-12A: model 12
            s.write(bytes.fromhex("FFFF0E04020002E8"))  # the same with a wrong checksum
            assert s.read(6) == bytes.fromhex("FFFF0E0210DF")  # error bit 4: checksum
    finally:
        assert _stop(proc) == 0
