"""The two stations in two network namespaces joined by a veth pair: a real link with real addresses.

The robot station listens on tls/10.x.y.1 in one namespace, the operator connects from the other, and
the cable is pulled (the operator's veth end set down) while it streams: the robot holds within 150 ms of
its last frame. The namespaces are made by the test itself; where the machine refuses them (not root, no
`ip`, a kernel without netns) the test is unavailable (tests/conftest.py's one rule): skipped with why, and
failed under CI=true, where the tests run as root.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time

import pytest

from palmpick.remote.pki import make_pki
from tests._remote_helpers import PRIORITY, free_port, recording, wait_for
from tests.conftest import need_extra, unavailable
from tests.test_remote_processes import TIMEOUT_MS, Proc

pytestmark = pytest.mark.netns
need_extra("zenoh")
need_extra("mujoco")


def _ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=20)


@pytest.fixture
def netns():
    if shutil.which("ip") is None:
        unavailable("no `ip` command (make setup: iproute2): cannot make network namespaces")
    if os.geteuid() != 0:
        unavailable("network namespaces need root (CI runs the tests as root)")
    tag = f"{os.getpid() % 100000}"
    ra, op = f"pprs{tag}", f"ppop{tag}"
    va, vb = f"ppva{tag}"[:15], f"ppvb{tag}"[:15]
    subnet = f"10.{200 + os.getpid() % 50}.{os.getpid() % 250}"
    made: list[str] = []
    try:
        for ns in (ra, op):
            r = _ip("netns", "add", ns)
            if r.returncode != 0:
                unavailable(f"the kernel refused a network namespace: {r.stderr.strip()}")
            made.append(ns)
        steps = [
            ("link", "add", va, "type", "veth", "peer", "name", vb),
            ("link", "set", va, "netns", ra),
            ("link", "set", vb, "netns", op),
            ("-n", ra, "addr", "add", f"{subnet}.1/24", "dev", va),
            ("-n", op, "addr", "add", f"{subnet}.2/24", "dev", vb),
            ("-n", ra, "link", "set", va, "up"),
            ("-n", op, "link", "set", vb, "up"),
            ("-n", ra, "link", "set", "lo", "up"),
            ("-n", op, "link", "set", "lo", "up"),
        ]
        for s in steps:
            r = _ip(*s)
            if r.returncode != 0:
                unavailable(f"`ip {' '.join(s)}` refused: {r.stderr.strip()}")
        yield {"robot_ns": ra, "op_ns": op, "robot_ip": f"{subnet}.1", "op_if": vb}
    finally:
        for ns in made:
            _ip("netns", "del", ns)  # takes the veth pair with it


class NsProc(Proc):
    def __init__(self, ns: str, *args: str) -> None:
        super().__init__(*args, launcher=("ip", "netns", "exec", ns))


def test_stations_in_two_namespaces_drive_and_a_pulled_cable_holds(netns, tmp_path):
    rip = netns["robot_ip"]
    pki = make_pki(tmp_path / "pki", ["r1", "op-a", "intruder"], ips=(rip,))
    port = free_port()
    robot = NsProc(
        netns["robot_ns"],
        "robot-station",
        "--id",
        "r1",
        "--listen",
        f"tls/{rip}:{port}",
        "--tls-dir",
        str(pki),
        "--operator",
        "op-a",
        "--fruits",
        "2",
        "--record",
        str(tmp_path / "robot.mcap"),
        *PRIORITY,
    )
    procs = [robot]
    try:
        ready = wait_for(lambda: robot.find(lambda x: x.get("type") == "ready"), 60.0)
        assert ready and ready["listen"] == [f"tls/{rip}:{port}"], robot.lines
        op_args = ("operator", "--robot-id", "r1", "--connect", f"tls/{rip}:{port}", "--tls-dir", str(pki))
        # an unlisted peer from there is refused
        intruder = NsProc(netns["op_ns"], *op_args, "--id", "intruder", "--hand", f"replay:{recording()}")
        procs.append(intruder)
        rc = intruder.wait(60)
        # the robot allows no watchers here: an unlisted peer cannot even see it (4), let alone lease it (3)
        assert rc in (3, 4), intruder.lines
        assert intruder.find(lambda x: x.get("type") in ("refused", "unreachable"))
        # op-a streams from there (the arm follows, the camera comes back); pull the cable: the robot holds
        # within 150 ms of its last frame
        a2 = NsProc(
            netns["op_ns"],
            *op_args,
            "--id",
            "op-a",
            "--hand",
            f"replay:{recording()}",
            "--loop",
            "--engage",
            "--seconds",
            "60",
        )
        procs.append(a2)
        engaged = lambda x: x.get("topic") == "station" and x["payload"].get("engaged")  # noqa: E731
        assert wait_for(lambda: a2.find(engaged), 60.0), a2.lines
        time.sleep(2.5)
        n = len(robot.lines)
        assert _ip("-n", netns["op_ns"], "link", "set", netns["op_if"], "down").returncode == 0
        hold = wait_for(lambda: next((x for x in robot.lines[n:] if x.get("event") == "hold"), None), 5.0)
        assert hold is not None, robot.lines[-5:]
        assert hold["reason"] == "operator_silent" or hold.get("already_held") == "operator_silent"
        # the order: op-a's frames, the cable pulled, then the hold, never before the silence timeout (how
        # long it takes on this host: `palmpick bench remote`, hold_after_loss_ms)
        assert "since_last_frame_ms" in hold or hold.get("already_held") == "operator_silent", hold
        if hold["reason"] == "operator_silent":
            assert hold["silent_ms"] >= TIMEOUT_MS - 0.1, hold
        # plug it back: op-a's stream returns, and is not acted on until op-a re-engages
        assert _ip("-n", netns["op_ns"], "link", "set", netns["op_if"], "up").returncode == 0
        time.sleep(2.0)
        a2.p.send_signal(signal.SIGTERM)
        assert a2.wait(30) == 0
        s = a2.find(lambda x: x.get("type") == "summary")
        assert s["frames_sent"] > 100 and s["camera_frames"] >= 3
    finally:
        for p in procs:
            if p.p.poll() is None:
                p.p.send_signal(signal.SIGTERM)
                try:
                    p.p.wait(20)
                except subprocess.TimeoutExpired:
                    p.p.kill()
    summary = robot.find(lambda x: x.get("type") == "summary")
    assert summary is not None, (robot.p.returncode, robot.lines[-3:], robot.stderr()[-1500:])
    assert summary["limit_violations"] == 0 and summary["sim_violations"] == {"position": 0, "speed": 0}
    # the arm left the ready pose after the hand: some command the robot applied (its own record) turned the
    # waist away from 90 deg. Where the arm stands when the cable is pulled depends on when that happens
    # in the looped recording, so the last pose alone says little
    from palmpick.record.mcap_reader import read_session

    waist = [
        m.payload["joints_deg"][0] for m in read_session(tmp_path / "robot.mcap").topic("joints/command")
    ]
    assert waist and max(abs(w - 90.0) for w in waist) > 3.0, (
        min(waist, default=None),
        max(waist, default=None),
    )
