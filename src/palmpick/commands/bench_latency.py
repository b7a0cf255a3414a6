"""palmpick bench latency: frame-to-acknowledgement latency of the lower computer over a pty.

The firmware emulator runs the board's core; its servos spend the wire time of a real Protocol 1.0 bus at
its baud and Return Delay Time (one SYNC_WRITE of goal + speed, then one READ round trip per servo: 1.0 has
no SYNC_READ). Measured here, once per setting:
  - stop-and-wait: the paper's loop (Fig. 11), the next command only after the previous acknowledgement;
    latency p50 / p99 and the rate it allows (the paper measured a 74.4 ms mean response)
  - streaming: commands pipelined (a few in flight), the sustained rate of acknowledged commands
at 1 Mbps with return delay 0 (palmpick's setting) and at the MX-28's factory settings (57,600 bps, 500 us),
and the fault figures: byte errors, dropped lines, a pulled cable and the watchdog's hold.
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import numpy as np

from palmpick.config import RobotConfig
from palmpick.link.codec import encode
from palmpick.link.params import servo_cdeg
from palmpick.robots.lower.emulator import start_emulator
from palmpick.robots.lower.robot import LowerRobot

PAPER_MEAN_RESPONSE_MS = 74.4


def _targets(cfg: RobotConfig, n: int) -> list[tuple[float, float, float, float]]:
    """A slow sweep inside the limits: joint targets as a hand would stream them."""
    lim = cfg.arm.limits_deg
    mid = lim.mean(axis=1)
    amp = (lim[:, 1] - lim[:, 0]) * 0.2
    return [tuple(float(x) for x in mid + amp * math.sin(2 * math.pi * i / 200)) for i in range(n)]  # type: ignore[misc]


def _pcts(ms: list[float]) -> dict:
    a = np.asarray(ms)
    return {
        "p50_ms": float(np.percentile(a, 50)),
        "p99_ms": float(np.percentile(a, 99)),
        "mean_ms": float(a.mean()),
    }


def _stop_and_wait(robot: LowerRobot, targets) -> dict:
    lat = []
    t0 = time.perf_counter()
    for q in targets:
        ack = robot.command_joints(q, 60.0)
        lat.append(ack.response_s * 1e3)
    total = time.perf_counter() - t0
    return {**_pcts(lat), "stop_and_wait_hz": len(targets) / total}


def _streaming(robot: LowerRobot, targets, window: int = 4) -> dict:
    """Pipelined: up to `window` commands in flight, as a sensor streaming faster than one round trip."""
    link = robot.link
    speed = min(6000, robot.params["vmax"])
    sent: dict[int, float] = {}
    acked = 0
    lat = []
    it = iter(targets)
    t0 = time.perf_counter()
    pending = True
    while pending or sent:
        while pending and len(sent) < window:
            q = next(it, None)
            if q is None:
                pending = False
                break
            seq = link.next_seq()
            link.send_line(encode("c", seq, (*servo_cdeg(robot.config, q), speed)))
            sent[seq] = time.perf_counter()
        if not sent:
            break
        r = link.read_reply(time.perf_counter() + 1.0)
        if r is None:
            break  # lost: a clean link loses nothing; the fault run uses the retrying path
        if r.seq in sent:
            lat.append((time.perf_counter() - sent.pop(r.seq)) * 1e3)
            acked += 1
    total = time.perf_counter() - t0
    return {
        "stream_hz": acked / total,
        "stream_acked": acked,
        "stream_p99_ms": _pcts(lat)["p99_ms"] if lat else None,
    }


def _setting(cfg: RobotConfig, n: int, baud: int, return_delay_us: int) -> dict:
    with start_emulator(cfg, baud=baud, return_delay_us=return_delay_us) as emu:
        # the board is set to this bus baud: the params' baud check must agree
        raw = dict(cfg.raw)
        raw["bus"] = {"baud": baud, "return_delay_us": return_delay_us}
        run_cfg = RobotConfig.from_dict(raw, cfg.source)
        robot = LowerRobot(emu.port, run_cfg)
        robot.connect()
        targets = _targets(run_cfg, n)
        robot.command_joints(targets[0], 60.0)  # warm-up
        saw = _stop_and_wait(robot, targets)
        stream = _streaming(robot, targets)
        robot.close()
    return {"baud": baud, "return_delay_us": return_delay_us, "commands": n, **saw, **stream}


def _direct_sdk(cfg: RobotConfig, n: int) -> dict:
    """The peer: the same command (SYNC_WRITE goal + speed, four READs) straight from dynamixel-sdk on the
    emulated bus (--servos-only), as the direct backend sends it; no board in between."""
    from palmpick.robots.dynamixel import open_bus
    from palmpick.robots.dynamixel.sdk_bus import BusError

    with start_emulator(cfg, servos_only=True) as emu:
        # 50 ms adapter latency (a 102 ms SDK timeout): the emulator shares a loaded host's cores
        robot = open_bus(emu.port, cfg, latency_ms=50.0)
        robot.connect()
        targets = _targets(cfg, n)
        lat, failures = [], 0
        t0 = time.perf_counter()
        for q in targets:
            try:
                lat.append(robot.command_joints(q, 60.0).response_s * 1e3)
            except BusError:  # the SDK does not retry: counted, not hidden
                failures += 1
        total = time.perf_counter() - t0
        robot.close()
    return {
        **_pcts(lat),
        "stop_and_wait_hz": n / total,
        "commands": n,
        "failed": failures,
        "read_retries": robot.bus.retries,
    }


def _faults(cfg: RobotConfig, n: int, byte_error_rate: float, drop_line_rate: float) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        log_path = Path(tmp) / "executed.log"
        link_path = str(Path(tmp) / "ttyPALMPICK")
        with start_emulator(
            cfg,
            exec_log=str(log_path),
            link=link_path,
            byte_error_rate=byte_error_rate,
            drop_line_rate=drop_line_rate,
        ) as emu:
            robot = LowerRobot(link_path, cfg, retries=6)
            # every line the host puts on the wire, to compare with what the firmware executed
            sent_lines: set[str] = set()
            robot.link.on_send = lambda data: sent_lines.add(data.decode().rstrip("\n"))
            robot.connect()
            lat, failures = [], 0
            for q in _targets(cfg, n):
                try:
                    lat.append(robot.command_joints(q, 60.0).response_s * 1e3)
                except Exception:  # counted, not hidden: the figure says how many never got through
                    failures += 1
            stats = robot.link.stats
            # a pulled cable: the device node vanishes for 300 ms and comes back (a USB re-plug)
            emu.control("faults 0 0")
            robot.command_joints(_targets(cfg, 1)[0], 60.0)
            emu.control("unplug 300")
            t_pull = time.perf_counter()
            time.sleep(0.05)
            recovered_cable = False
            while time.perf_counter() - t_pull < 5.0:
                try:
                    robot.command_joints(_targets(cfg, 1)[0], 60.0)
                    recovered_cable = True
                    break
                except Exception:
                    time.sleep(0.02)
            unplug_recovery_ms = (time.perf_counter() - t_pull) * 1e3
            # the watchdog: the host falls silent after a command
            robot.command_joints(_targets(cfg, 2)[1], 60.0)
            t_silent = time.perf_counter()
            hold_ms = None
            while time.perf_counter() - t_silent < 3.0:
                if emu.stats()["holding"]:
                    hold_ms = (time.perf_counter() - t_silent) * 1e3
                    break
                time.sleep(0.005)
            emu_stats = emu.stats()
            robot.close()
        executed = [ln for ln in log_path.read_text().splitlines() if ln]
    corrupted_executed = sum(1 for ln in executed if ln not in sent_lines)
    return {
        "byte_error_rate": byte_error_rate,
        "drop_line_rate": drop_line_rate,
        "commands": n,
        "corrupted_executed": corrupted_executed,
        "executed": len(executed),
        "not_acknowledged": failures,
        "recovered": failures == 0 and recovered_cable,
        "retransmits": stats.retransmits,
        "timeouts": stats.timeouts,
        "bad_lines_host": stats.bad_lines,
        "bad_lines_board": emu_stats["bad_lines"],
        "corrupted_bytes": emu_stats["corrupted_bytes"],
        "dropped_lines": emu_stats["dropped_lines"],
        "p99_ms": _pcts(lat)["p99_ms"] if lat else None,
        "unplug_ms": 300,
        "unplug_recovery_ms": unplug_recovery_ms if recovered_cable else None,
        "reconnects": stats.reconnects,
        "watchdog_ms": robot.params["wdt_ms"],
        "watchdog_hold_ms": hold_ms,
    }


def run(cfg: RobotConfig, n: int = 2000, n_faults: int = 2000) -> dict:
    fast = _setting(cfg, n, 1_000_000, 0)
    factory = _setting(cfg, max(200, n // 5), 57_600, 500)
    faults = _faults(cfg, n_faults, 1e-3, 0.01)
    direct = _direct_sdk(cfg, max(200, n // 5))
    return {
        "p50_ms": fast["p50_ms"],
        "p99_ms": fast["p99_ms"],
        "stream_hz": fast["stream_hz"],
        "stop_and_wait_hz": fast["stop_and_wait_hz"],
        "baud": fast["baud"],
        "return_delay_us": 0,
        "mean_ms": fast["mean_ms"],
        "paper_mean_response_ms": PAPER_MEAN_RESPONSE_MS,
        "goal": {"p99_ms_max": 5.0, "stream_hz_min": 110.0},
        "factory": factory,
        "direct_sdk": direct,
        "faults": faults,
    }


def from_cli(cfg: RobotConfig, args) -> dict:
    if getattr(args, "quick", False):
        return run(cfg, n=300, n_faults=300)
    return run(cfg)
