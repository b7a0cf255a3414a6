"""`palmpick bench remote`: the remote link on loopback, both stations as separate processes.

Measures, over mutual TLS with the generated access control (as a deployment runs it):
- p50_ms / p99_ms: hand frame published at the operator -> joint command applied at the robot (the robot's
  command_joints returned), from the sender's timestamp in the envelope to the robot's clock after the
  command; one host, one clock. A warm-up of `warmup` frames is excluded (and said so in the output).
- hold_after_loss_ms: the operator falls silent -> the robot has applied the hold: the last hand message's
  send time to the robot's send time of its `operator_silent` safety message; the median of `losses`
  silences (each after re-engaging and 30 frames of streaming), with their max and every value in
  `hold_after_loss` (the tests assert only the order of these events; the time is measured here).
- unauthorised_refused: an operator whose certificate is CA-signed but not listed gets no lease, no control
  and moves nothing (the robot received none of its frames).
Also reported: the transport part (published -> the robot's callback) and the wait for the loop's lock, so a
slow figure says where the time went. Where allowed (root) the robot station runs SCHED_RR (--priority
realtime) and the operator (this process) at nice -10. The figures are
of this host as it is: on a 2-core machine shared with other work the tail is the scheduler's.
"""

from __future__ import annotations

import dataclasses
import gc
import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from palmpick.config import RobotConfig
from palmpick.hand.sources.replay import read_recording
from palmpick.remote.operator_station import LeaseRefused, OperatorStation, RemoteError
from palmpick.remote.pki import make_pki
from palmpick.remote.zsession import TlsFiles, ZenohOptions

ROBOT, OPERATOR, INTRUDER = "bench-robot", "bench-op", "intruder"
RECORDING = "leapjs-playback/decoded/test-paddle-rightwards.json"  # 100 Hz, one right hand throughout


def leap_data_dir() -> Path:
    env = os.environ.get("PALMPICK_LEAP_DATA")
    if env:
        return Path(env)
    return (Path(__file__).resolve().parents[3] / "../shared/data/leap").resolve()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _frames(n: int, rate_hz: float = 100.0):
    """The recording, back and forth, n frames with device time going forward at rate_hz."""
    base = list(read_recording(leap_data_dir() / RECORDING))
    seq = base + base[::-1]

    t0 = seq[0].timestamp_us
    return [
        dataclasses.replace(seq[i % len(seq)], timestamp_us=t0 + int(i * 1e6 / rate_hz)) for i in range(n)
    ]


def start_robot_station(
    tls_dir: Path, port: int, extra: list[str] | None = None
) -> tuple[subprocess.Popen[str], dict[str, Any]]:
    """The robot station started, and its ready line (what it opened, its priority)."""
    cmd = [
        sys.executable,
        "-m",
        "palmpick.cli",
        "robot-station",
        "--id",
        ROBOT,
        "--listen",
        f"tls/127.0.0.1:{port}",
        "--tls-dir",
        str(tls_dir),
        "--operator",
        OPERATOR,
        "--no-camera",
        *(["--priority", "realtime"] if os.geteuid() == 0 else []),
        *(extra or []),
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    assert proc.stdout is not None  # stdout=PIPE
    out = proc.stdout
    line = out.readline()
    if line and json.loads(line).get("type") == "station":
        line = out.readline()  # then the ready line
    if not line or json.loads(line).get("type") != "ready":
        proc.kill()
        raise RuntimeError(f"robot station did not start: {line!r}")
    # keep reading its output so a full pipe never blocks it
    threading.Thread(target=lambda: [None for _ in out], daemon=True).start()
    return proc, json.loads(line)


def run(
    cfg: RobotConfig, frames: int = 2000, warmup: int = 200, rate_hz: float = 100.0, losses: int = 20
) -> dict:
    if os.geteuid() == 0:
        # both stations ahead of other work, as a deployment runs them (the robot station: --priority high);
        # set before Zenoh starts its threads, which inherit it
        os.setpriority(os.PRIO_PROCESS, 0, -10)
    with tempfile.TemporaryDirectory(prefix="palmpick-bench-remote-") as tmp:
        tls_dir = make_pki(Path(tmp), [ROBOT, OPERATOR, INTRUDER])
        port = free_port()
        proc, ready = start_robot_station(tls_dir, port)
        try:
            return _measure(cfg, tls_dir, port, frames, warmup, rate_hz, losses) | {
                "robot_priority": ready["priority"]
            }
        finally:
            proc.terminate()
            try:
                proc.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()


def _opts(tls_dir: Path, who: str, port: int) -> ZenohOptions:
    return ZenohOptions(connect=(f"tls/127.0.0.1:{port}",), tls=TlsFiles.from_dir(tls_dir, who))


def _measure(cfg, tls_dir, port, n_frames, warmup, rate_hz, losses) -> dict:
    op = OperatorStation(OPERATOR, ROBOT, _opts(tls_dir, OPERATOR, port), cfg)
    op.open()
    try:
        op.wait_for_robot(15.0)
        op.acquire()
        op.control.set_mode("ready")
        op.control.set_collaborative(True)
        frames = _frames(warmup + n_frames, rate_hz)
        tail = _frames(50, rate_hz)
        gc.freeze()  # as OperatorStation.run does once its source is open
        period = 1.0 / rate_hz
        reengaged = 0
        t_next = time.monotonic()
        for i, f in enumerate(frames):
            if i == warmup:
                # the arm has reached the hand; should the warm-up have held (a start-up stall on a busy host),
                # engage again, so the measured frames are the ones that drive the arm
                op.control.set_collaborative(True)
                op.control._ask({"action": "reset_latency"})
                holds0 = op.request("control", {"action": "stats"})["holds_on_silence"]
            op.feed(f)
            if i > warmup and i % 25 == 0 and not (op.latest.get("joints/state") or {}).get("engaged", True):
                # a stall on this shared host held the arm (as it must); engage again and go on measuring
                op.control.set_collaborative(True)
                reengaged += 1
            t_next += period
            time.sleep(max(0.0, t_next - time.monotonic()))
        time.sleep(0.05)
        stats = op.request("control", {"action": "stats"})
        # fall silent, `losses` times: when does the robot hold? (re-engaged first each time: a stream
        # starved on a busy host is silence too, and stays held until re-engaged)
        holds_ms = []
        t_dev = int(1e6 * (n_frames + warmup) / rate_hz)
        for _ in range(losses):
            op.control.set_collaborative(True)
            for f in tail[:30]:
                op.feed(dataclasses.replace(f, timestamp_us=f.timestamp_us + t_dev))
                time.sleep(period)
            t_dev += int(1e6 * 60 / rate_hz)
            last_sent = op.last_hand_t_ns
            assert last_sent is not None  # a frame was just sent

            def silent(after: int = last_sent) -> list[int]:
                return [t for t, p in list(op.station_holds) if p["hold"] == "operator_silent" and t > after]

            t_end = time.monotonic() + 2.0
            while time.monotonic() < t_end and not silent():
                time.sleep(0.005)
            if silent():
                holds_ms.append(round((silent()[0] - last_sent) / 1e6, 1))
        before = op.request("control", {"action": "stats"})
        refused = _intruder(cfg, tls_dir, port, op, frames[:50])
        after = op.request("control", {"action": "stats"})
    finally:
        op.close()
    lat = stats["latency_ms"]
    return {
        "p50_ms": lat["p50"],
        "p99_ms": lat["p99"],
        "max_ms": lat["max"],
        "transport_ms": stats["transport_ms"],
        "lock_wait_ms": stats["lock_wait_ms"],
        "hold_after_loss_ms": None if not holds_ms else round(statistics.median(holds_ms), 1),
        "hold_after_loss_max_ms": max(holds_ms, default=None),
        "hold_after_loss": {"n": len(holds_ms), "of": losses, "values_ms": holds_ms},
        "unauthorised_refused": refused and after["hand_received"] == before["hand_received"],
        "frames": n_frames,
        "frames_applied": lat["n"],  # the rest were lost on the way (Zenoh drops, never queues, hand data)
        "holds_during_run": stats["holds_on_silence"] - holds0,  # each re-engaged by the bench
        "reengaged": reengaged,
        "warmup_frames": warmup,
        "rate_hz": rate_hz,
        "dropped": stats["dropped"],
        "limit_violations": after["limit_violations"],
        "transport": "tls (mutual) + access control, loopback, separate processes",
    }


def _intruder(cfg, tls_dir, port, op: OperatorStation, frames) -> bool:
    """A CA-signed peer that is not a listed operator: every request must go unanswered or refused."""
    intruder = OperatorStation(INTRUDER, ROBOT, _opts(tls_dir, INTRUDER, port), cfg)
    intruder.open()
    try:
        time.sleep(0.3)
        try:
            intruder.acquire()
            return False
        except LeaseRefused:
            pass
        try:
            intruder.control.set_collaborative(True)
            return False
        except (RemoteError, ValueError):
            pass
        stop = threading.Event()
        intruder.run(frames, stop)
        time.sleep(0.2)
        return True
    finally:
        intruder.close()


def from_cli(cfg: RobotConfig, args) -> dict:
    if getattr(args, "quick", False):
        return run(cfg, frames=300, warmup=50, losses=3)
    return run(cfg)
