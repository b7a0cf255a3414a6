"""Both stations as separate processes (the `palmpick` commands), mutual TLS over loopback, scouting off.

A hand recording replayed at the operator moves the simulated arm at the robot and the robot's camera
reaches the operator; while one operator holds the lease a second authorised one is refused and an
unlisted one gets no answer at all; killing the operator (SIGKILL) makes the robot hold within 150 ms
of its last frame; an e-stop from the other operator is acknowledged.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from palmpick.remote.pki import make_pki
from tests._remote_helpers import PRIORITY, free_port, recording, wait_for
from tests.conftest import need_extra

need_extra("zenoh")
need_extra("mujoco")

EXE = str(Path(sys.executable).with_name("palmpick"))


class Proc:
    """A palmpick process whose JSON lines are collected as they come."""

    def __init__(self, *args: str) -> None:
        self.p = subprocess.Popen([EXE, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.lines: list[dict] = []
        self._t = threading.Thread(target=self._read, daemon=True)
        self._t.start()

    def _read(self) -> None:
        for line in self.p.stdout:
            try:
                self.lines.append(json.loads(line))
            except json.JSONDecodeError:
                self.lines.append({"raw": line})

    def find(self, pred):
        return next((x for x in self.lines if pred(x)), None)

    def wait(self, timeout: float = 60.0) -> int:
        rc = self.p.wait(timeout)
        self._t.join(5)
        return rc

    def stderr(self) -> str:
        return self.p.stderr.read() if self.p.poll() is not None else ""


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    pki = make_pki(tmp_path_factory.mktemp("pki"), ["r1", "op-a", "op-b", "intruder"])
    port = free_port()
    robot = Proc(
        "robot-station",
        "--id",
        "r1",
        "--listen",
        f"tls/127.0.0.1:{port}",
        "--tls-dir",
        str(pki),
        "--operator",
        "op-a",
        "--operator",
        "op-b",
        "--watchers",
        "--fruits",
        "2",
        "--record",
        str(pki / "session.mcap"),
        *PRIORITY,
    )
    ready = wait_for(lambda: robot.find(lambda x: x.get("type") == "ready"), 60.0)
    assert ready, robot.stderr()
    assert ready["auth"] == "tls+acl" and ready["operators"] == ["op-a", "op-b"]
    yield pki, port, robot
    if robot.p.poll() is None:
        robot.p.send_signal(signal.SIGTERM)
        robot.wait(30)


def _operator(pki, port, who, *args):
    return Proc(
        "operator",
        "--id",
        who,
        "--robot-id",
        "r1",
        "--connect",
        f"tls/127.0.0.1:{port}",
        "--tls-dir",
        str(pki),
        *args,
    )


def _stream_in_time(start) -> tuple[Proc, dict]:
    """Run the operator `start()` makes until one run streamed its recording without starving.

    A host that pauses the operator's process past the robot's silence timeout makes the robot hold, rightly
    (the silence tests' subject), and the rest of that recording is refused. Such a run is told apart by the
    operator's own count of pauses past 80 % of that timeout (`long_send_gaps`, from its summary) and run
    again, at most three times. A run that streamed in time is returned whatever the robot did with it, so
    a wrong hold on such a run fails the caller's assertions."""
    runs = []
    for _ in range(3):
        op = start()
        assert op.wait(90) == 0, op.stderr()
        summary = op.find(lambda x: x.get("type") == "summary")
        runs.append(summary["max_send_gap_ms"])
        if summary["long_send_gaps"] == 0:
            return op, summary
    pytest.fail(f"the host starved the operator on every run (longest send gaps, ms): {runs}")


def test_replay_at_the_operator_moves_the_arm_and_the_camera_comes_back(site):
    pki, port, robot = site
    op, summary = _stream_in_time(
        lambda: _operator(pki, port, "op-a", "--hand", f"replay:{recording()}", "--engage", "--seconds", "6")
    )
    lease = op.find(lambda x: x.get("type") == "lease")
    assert lease["granted"] and lease["holder"] == "op-a"
    assert summary["frames_sent"] == 367
    assert summary["camera_frames"] >= 3 and summary["camera_shape"] == [120, 160, 3]
    waist = summary["robot_state"]["joints_deg"][0]
    assert waist < 80.0  # from the ready pose (waist 90) toward the operator's right (Fig. 10)


def test_lease_refusals_kill_hold_and_estop(site):
    pki, port, robot = site
    a = _operator(
        pki, port, "op-a", "--hand", f"replay:{recording()}", "--loop", "--engage", "--seconds", "60"
    )
    engaged = lambda x: x.get("topic") == "station" and x["payload"].get("engaged")  # noqa: E731
    assert wait_for(lambda: a.find(engaged), 60.0), a.lines
    time.sleep(2.5)  # the recording is read and streams: the arm follows op-a's hand
    b = _operator(pki, port, "op-b", "--hand", f"replay:{recording()}")
    assert b.wait(60) == 3
    refused = b.find(lambda x: x.get("type") == "refused")
    assert refused["reason"] == "held_by_other" and refused["holder"] == "op-a"
    intruder = _operator(pki, port, "intruder", "--hand", f"replay:{recording()}")
    assert intruder.wait(60) == 3
    assert "did not answer" in intruder.find(lambda x: x.get("type") == "refused")["reason"]
    n_before = len(robot.lines)
    a.p.send_signal(signal.SIGKILL)  # a crashed operator: no goodbye
    a.wait(10)
    hold = wait_for(lambda: next((x for x in robot.lines[n_before:] if x.get("event") == "hold"), None), 5.0)
    assert hold is not None, robot.lines[-5:]
    assert hold["reason"] in ("operator_silent", "operator_gone")
    # either this hold stopped op-a's stream, or the robot had held already (op-a's stream stalled while the
    # other processes started on this 2-core machine): every hold that stopped a stream came within 150 ms
    assert "since_last_frame_ms" in hold or hold["already_held"] == "operator_silent"
    stopping = [x for x in robot.lines if x.get("event") == "hold" and "since_last_frame_ms" in x]
    assert stopping and all(x["since_last_frame_ms"] <= 150.0 for x in stopping), stopping
    ack = _operator(pki, port, "op-b", "--estop")
    assert ack.wait(60) == 0
    line = ack.find(lambda x: x.get("type") == "estop_ack")
    assert line["stopped"] is True and line["by"] == "op-b"
    robot.p.send_signal(signal.SIGTERM)
    assert robot.wait(30) == 0
    summary = robot.find(lambda x: x.get("type") == "summary")
    assert summary["limit_violations"] == 0 and summary["sim_violations"] == {"position": 0, "speed": 0}
    assert summary["estops"] == 1 and summary["hand_applied"] > 300
    # the robot station recorded the session next to the arm (record/): the commands it applied
    from palmpick.record.mcap_reader import read_session

    session = read_session(pki / "session.mcap")
    assert len(session.topic("joints/command")) > 300 and session.topic("safety")


def test_the_robot_station_drives_the_lower_computer_over_a_pty():
    """The same remote chain on `--robot serial:PORT`: palmpick's firmware emulator on a real pty."""
    emu = Proc("emulate")
    procs = [emu]
    try:
        first = wait_for(lambda: emu.lines[:1], 30.0)
        if not first or "port" not in first[0]:
            pytest.skip(f"the firmware emulator did not start (build it with make): {emu.lines[:2]}")
        port = free_port()
        robot = Proc(
            "robot-station",
            "--id",
            "r1",
            "--robot",
            f"serial:{first[0]['port']}",
            "--listen",
            f"tcp/127.0.0.1:{port}",
            *PRIORITY,
        )
        procs.append(robot)
        ready = wait_for(lambda: robot.find(lambda x: x.get("type") == "ready"), 60.0)
        assert ready and ready["backend"].startswith("lower computer"), robot.lines

        def operator() -> Proc:
            op = Proc(
                "operator",
                *("--id", "op-a", "--robot-id", "r1", "--connect", f"tcp/127.0.0.1:{port}"),
                *("--hand", f"replay:{recording()}", "--engage"),
            )
            procs.append(op)
            return op

        op, summary = _stream_in_time(operator)
        assert summary["frames_sent"] == 367
        n_runs = sum(1 for p in procs if p.p.args[1] == "operator")
        robot.p.send_signal(signal.SIGTERM)
        assert robot.wait(30) == 0
        s = robot.find(lambda x: x.get("type") == "summary")
        # the run that streamed in time was applied whole; each run ends in a hold on silence, as the
        # operator exits without a goodbye (starved runs before it held mid-stream, as they must)
        assert s["holds_on_silence"] <= n_runs and s["limit_violations"] == 0, s
        assert s["hand_applied"] >= 360, s
        assert abs(s["joints_deg"][0] - 90.0) > 3.0, s  # the emulated servos followed the hand
    finally:
        for p in procs:
            if p.p.poll() is None:
                p.p.send_signal(signal.SIGTERM)
                try:
                    p.wait(20)
                except subprocess.TimeoutExpired:
                    p.p.kill()
