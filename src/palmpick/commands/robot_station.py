"""`palmpick robot-station`: the robot's half of remote operation (docs/remote.md), next to the arm.

Prints one JSON object per line: first {"type": "ready", "robot", "backend", "listen", "connect", "auth",
"operators", "watchers"}, then station events (lease, hold, estop), and at exit (SIGINT, SIGTERM or
--seconds) {"type": "summary", ...}.
"""

from __future__ import annotations

import argparse
import os
import signal
import threading
import time

from palmpick.commands._common import (
    add_config_option,
    add_robot_option,
    add_tree_options,
    emit,
    output_file,
    positive_float,
)
from palmpick.commands._remote_args import add_zenoh_options, zenoh_options
from palmpick.errors import ConfigError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--id", default="r1", help="this robot's id, its key in palmpick/robot/<id> (default r1)")
    add_robot_option(p, ("sim", "serial", "dynamixel"))
    p.add_argument(
        "--operator",
        action="append",
        default=[],
        metavar="CN",
        help="an operator allowed to drive (its certificate CN; needs --tls-dir); repeat for more",
    )
    p.add_argument("--watchers", action="store_true", help="peers not listed may watch state and camera")
    add_tree_options(p, fruits=6, seed=1)
    p.add_argument("--no-camera", action="store_true", help="do not publish the robot's camera")
    p.add_argument(
        "--record", metavar="FILE.mcap", type=output_file(".mcap"), help="record the session (MCAP)"
    )
    p.add_argument(
        "--seconds", type=positive_float, help="stop after this many seconds (default: until Ctrl-C)"
    )
    p.add_argument(
        "--priority",
        choices=("normal", "high", "realtime"),
        default="normal",
        help="scheduling of the station: high = nice -10, realtime = SCHED_RR (needs root or "
        "CAP_SYS_NICE); keeps the hold-on-silence bound on a busy host",
    )
    add_zenoh_options(p, ["tcp/127.0.0.1:7447"], None)
    add_config_option(p)


def make_robot(spec: str, cfg, fruits: int, seed: int):
    """sim, serial:PORT (the lower computer) or dynamixel:PORT, named and opened as every palmpick command
    does (robots/spec.py)."""
    from palmpick.robots.spec import open_robot

    return open_robot(spec, cfg, fruits, seed).robot


def run(args: argparse.Namespace) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")  # the camera renders headless
    from palmpick.config import load_config
    from palmpick.remote.robot_station import RobotStation, station_session
    from palmpick.session import simulated

    priority = set_priority(args.priority)  # before any thread starts: threads inherit it
    cfg = load_config(args.config)
    rcfg = cfg.remote
    zopts = zenoh_options(args, args.id, operators=tuple(args.operator), watchers=args.watchers)
    robot = make_robot(args.robot, cfg, args.fruits, args.seed)
    # the simulator brings its own clock (the station runs it in real time); a real arm runs on the wall
    session = station_session(cfg, robot, record=args.record, metadata={"remote_robot": args.id})
    loop = session.loop
    try:
        station = RobotStation(args.id, loop, zopts, rcfg, on_event=_printer())
        camera = None
        if not args.no_camera and rcfg.camera_hz > 0 and robot.capabilities.camera:
            from palmpick.robots.sim.camera_process import CameraProcess

            camera = station.camera = CameraProcess(robot, station.lock, rcfg.camera_size)
        done = threading.Event()
        signal.signal(signal.SIGTERM, lambda *_: done.set())
        station.start()
    except BaseException:
        session.close_recorder(remove=True)  # the station never ran (a port in use...): no empty session
        raise
    emit(
        {
            "type": "ready",
            "robot": args.id,
            "backend": robot.capabilities.name,
            "listen": list(zopts.listen),
            "connect": list(zopts.connect),
            "auth": "tls+acl" if zopts.tls else "none (loopback only)",
            "operators": list(zopts.operators),
            "watchers": zopts.watchers,
            "hold_bound_ms": rcfg.hold_bound_ms,
            "priority": priority,
        }
    )
    end = time.monotonic() + args.seconds if args.seconds else None
    try:
        while not done.wait(0.1):
            if end is not None and time.monotonic() >= end:
                break
    except KeyboardInterrupt:
        pass
    finally:
        station.close()
        if camera is not None:
            camera.close()
        session.close_recorder()
    ls = loop.stats
    emit(
        {"type": "summary"}
        | station.stats_dict()
        | {
            "max_step_ratio": ls.max_step_ratio,
            "picks": [{"accepted": p.accepted, "refusal": p.refusal, "result": p.result} for p in loop.picks],
            "sim_violations": None if simulated(robot) is None else robot.violations,
            "joints_deg": list(robot.state().joints_deg),
            "mode": loop.modes.mode,
        }
    )
    return 0


def set_priority(level: str) -> str:
    """Ask the OS to schedule the station ahead of other work; says what it got (never silently less)."""
    if level == "normal":
        return "normal"
    try:
        if level == "high":
            os.setpriority(os.PRIO_PROCESS, 0, -10)
            return "nice -10"
        os.sched_setscheduler(0, os.SCHED_RR, os.sched_param(10))
        return "SCHED_RR 10"
    except (PermissionError, OSError) as exc:
        raise ConfigError(
            "--priority", f"{level} refused by the OS ({exc}); run as root or with CAP_SYS_NICE"
        ) from exc


def _printer():
    last: dict[str, object] = {}

    def show(event: dict) -> None:
        key = (event.get("type"), event.get("event"), event.get("reason"), event.get("op"))
        if last.get("key") == key and event.get("event") == "control":
            return
        last["key"] = key
        emit(event)

    return show
