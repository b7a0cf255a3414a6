"""Shared by tests/test_remote_*.py: free loopback ports, a throwaway PKI and its bad certificates, one
connection attempt, the recording to replay."""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
from collections.abc import Iterator
from pathlib import Path

from tests._wait import until
from tests.hand_fixtures import data_file

# 367 frames at 100 Hz of one right hand moving to the operator's right (leapjs-playback, Apache-2.0)
PADDLE = "leapjs-playback/decoded/test-paddle-rightwards.json"


# The robot station's hold bound is a scheduling bound: on this shared 2-core machine other work can starve
# it, so where we may (root), the station runs as a deployment should, ahead of other processes (SCHED_RR:
# at nice -10 a load of 8 on 2 cores still delayed the watchdog past 150 ms once in a few runs).
PRIORITY = ("--priority", "realtime") if os.geteuid() == 0 else ()


def recording() -> Path:
    return data_file(PADDLE)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(pred, timeout_s: float = 10.0, period_s: float = 0.01):
    return until(pred, timeout_s, period_s)


def try_connect(port: int, tls, host: str = "127.0.0.1") -> str | None:
    """One attempt to open a Zenoh session to host:port (tls/ with `tls` files, else plain tcp/).

    Returns None if it opened (then closes it), else Zenoh's reason. `connect/timeout_ms` 0 makes one
    attempt and `exit_on_failure` turns its failure into an error at open: the reason is the refusal
    itself (a TLS alert from the far side, this side's certificate check, the far side hanging up), not a
    timeout the test chose."""
    from palmpick.errors import ConfigError
    from palmpick.remote.zsession import ZenohOptions, open_session

    proto = "tcp" if tls is None else "tls"
    opts = ZenohOptions(
        connect=(f"{proto}/{host}:{port}",),
        tls=tls,
        extra={"connect/exit_on_failure": True, "connect/timeout_ms": 0},
    )
    try:
        s = open_session(opts)
    except ConfigError as exc:
        return str(exc)
    s.close()
    return None


def expired_cert(pki: Path, name: str, out: Path) -> tuple[Path, Path]:
    """A key and a certificate for `name`, signed by pki's CA, valid January 2020 only.

    `openssl x509 -days` counts from now; `openssl ca` takes explicit -startdate/-enddate, so no clock
    needs changing. Returns (certificate, key), the order TlsFiles takes after the CA."""
    work = out / f"expired-{name}"
    work.mkdir(parents=True)
    (work / "index.txt").write_text("")
    (work / "serial").write_text("1000\n")
    (work / "ca.cnf").write_text(
        f"[ca]\ndefault_ca = d\n[d]\ndatabase = {work}/index.txt\nnew_certs_dir = {work}\n"
        f"serial = {work}/serial\ndefault_md = sha256\npolicy = p\nunique_subject = no\n"
        "[p]\ncommonName = supplied\n"
    )
    (work / "ext").write_text(
        "subjectAltName=DNS:localhost,IP:127.0.0.1\nbasicConstraints=CA:FALSE\n"
        "keyUsage=digitalSignature\nextendedKeyUsage=serverAuth,clientAuth\n"
    )
    key, csr, pem = work / f"{name}.key", work / f"{name}.csr", work / f"{name}.pem"
    for cmd in (
        ["req", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"]
        + ["-keyout", str(key), "-out", str(csr), "-subj", f"/CN={name}"],
        ["ca", "-batch", "-notext", "-config", str(work / "ca.cnf"), "-cert", str(pki / "ca.pem")]
        + ["-keyfile", str(pki / "ca.key"), "-in", str(csr), "-out", str(pem), "-extfile", str(work / "ext")]
        + ["-startdate", "20200101000000Z", "-enddate", "20200201000000Z"],
    ):
        r = subprocess.run(["openssl", *cmd], capture_output=True, text=True, check=False)
        assert r.returncode == 0, r.stderr
    dates = subprocess.run(
        ["openssl", "x509", "-in", str(pem), "-noout", "-enddate"], capture_output=True, text=True, check=True
    )
    assert dates.stdout.strip() == "notAfter=Feb  1 00:00:00 2020 GMT", dates.stdout
    return pem, key


@contextlib.contextmanager
def sim_station(config) -> Iterator[tuple]:
    """A robot station "r1" on the MuJoCo arm (2 fruit, seed 1) listening on a free loopback port, and a
    factory of operator stations connected to it (each opened and waiting for the robot); all closed after.
    Yields (station, robot, operator, port)."""
    from palmpick.remote.operator_station import OperatorStation
    from palmpick.remote.robot_station import RobotStation, station_loop
    from palmpick.remote.zsession import ZenohOptions
    from palmpick.robots.sim.robot import SimRobot
    from palmpick.robots.sim.scene import make_scene

    port = free_port()
    robot = SimRobot(config, make_scene(config, 2, 1))
    st = RobotStation("r1", station_loop(config, robot), ZenohOptions(listen=(f"tcp/127.0.0.1:{port}",)))
    st.start()
    ops = []

    def operator(name="op-a"):
        op = OperatorStation(name, "r1", ZenohOptions(connect=(f"tcp/127.0.0.1:{port}",)), config)
        op.open()
        op.wait_for_robot(10.0)
        ops.append(op)
        return op

    try:
        yield st, robot, operator, port
    finally:
        for op in ops:
            op.close()
        st.close()
