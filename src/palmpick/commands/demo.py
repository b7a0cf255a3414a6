"""`palmpick demo`: the whole mission: the synthetic operator picks a seeded citrus tree with the simulated arm.

Default: the MuJoCo robot and the synthetic operator, at the wall clock's pace, with the operator
interface in the browser. `--headless` runs as fast as the host steps the physics and prints the
operational test of the paper's Table 4; the last line (with --json) is the report docs/architecture.md describes.
Other hands (`--hand leap`, `--hand replay:FILE`) steer the simulated arm through the same loop; a real
arm (`--robot serial:PORT`) needs a real or recorded hand. The robot and hand in use are printed first;
nothing switches silently.
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
from collections.abc import Iterable
from typing import TYPE_CHECKING, cast

from palmpick.commands._common import (
    add_config_option,
    add_session_options,
    emit,
    input_file,
    output_file,
    positive_float,
    tcp_port,
)
from palmpick.errors import InputError, PalmpickError

if TYPE_CHECKING:
    from palmpick.hand.frame import HandFrame
    from palmpick.robots.sim.robot import SimRobot


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_session_options(
        p,
        ("sim", "serial", "dynamixel"),
        ("synthetic", "leap", "replay"),
        "synthetic",
        fruits=12,
        seed=7,
        seeds="the tree and the operator",
    )
    p.add_argument("--headless", action="store_true", help="no interface; as fast as the physics runs")
    p.add_argument(
        "--operator",
        choices=("human", "oracle"),
        help="the synthetic operator (--hand synthetic): human (default: a person's perception, movements "
        "and reaction times) or oracle (the exact inverse of eq. 28 on the true fruit)",
    )
    p.add_argument(
        "--assist",
        choices=("off", "snap", "auto"),
        help="the picking assist (--hand synthetic; default: the config's [assist] mode): off (the paper's), "
        "snap (the target pulled toward the fruit the hand heads for) or auto (a confirmed fruit approached "
        "and picked by the arm); docs/assist.md",
    )
    p.add_argument("--json", action="store_true", help="one JSON object per line; the last is the report")
    p.add_argument(
        "--loop-mode",
        choices=("stream", "stop_and_wait"),
        default="stream",
        help="stream (default) or the paper's stop-and-wait",
    )
    p.add_argument(
        "--port", type=tcp_port, default=8080, help="the interface's port (default 8080; 0: any free)"
    )
    p.add_argument(
        "--seconds",
        type=positive_float,
        help="with the interface: serve the page this many seconds after the mission (default: until Ctrl-C)",
    )
    p.add_argument(
        "--record",
        metavar="FILE.mcap",
        type=output_file(".mcap"),
        help="record the session (palmpick report / replay read it)",
    )
    add_config_option(p)


def _say(args: argparse.Namespace, obj: dict, text: str) -> None:
    if args.json:
        emit(obj)
    else:
        print(text, flush=True)


def run(args: argparse.Namespace) -> int:
    from palmpick.config import load_config

    if args.hand.startswith("replay:"):
        input_file(args.hand.split(":", 1)[1], "recording")  # before the simulator is built
    cfg = load_config(args.config)
    from palmpick.robots.spec import parse_robot_spec

    parse_robot_spec(args.robot)  # an unknown robot is named before anything opens
    if args.operator is not None and args.hand != "synthetic":
        raise PalmpickError(f"--operator is the synthetic operator's: --hand {args.hand} has its own")
    if getattr(args, "assist", None) is not None and args.hand != "synthetic":
        raise PalmpickError("--assist is the synthetic mission's: a live session sets it in the interface")
    if args.hand == "synthetic":
        if args.robot != "sim":
            raise PalmpickError(
                "--hand synthetic needs the simulated tree (--robot sim): a real arm needs a real hand"
            )
        return _synthetic(args, cfg)
    return _other_hand(args, cfg)


def _synthetic(args: argparse.Namespace, cfg) -> int:
    from palmpick.mission.harvest import Mission

    if not args.headless:
        _port_free(args.port)  # before MuJoCo builds anything: a taken port is one line, exit 1
    lock = threading.RLock()
    mission = Mission(
        cfg,
        args.fruits,
        args.seed,
        loop_mode=args.loop_mode,
        realtime=not args.headless,
        lock=lock,
        operator=args.operator or "human",
        assist=args.assist,
    )
    _say(
        args,
        {
            "type": "start",
            "robot": mission.sim.capabilities.name,
            "hand": "synthetic",
            "operator": mission.operator.name,
            "assist": mission.loop.assist_mode,
            "fruits": args.fruits,
            "seed": args.seed,
        },
        f"palmpick demo: robot {mission.sim.capabilities.name}, hand synthetic {mission.operator.name} operator "
        f"(seed {args.seed}), assist {mission.loop.assist_mode}, "
        f"{args.fruits} fruit",
    )
    ui = None if args.headless else _open_interface(args, cfg, mission, lock)
    from palmpick.session import open_recorder

    # every event of the loop (each ack's response time too, for the report's Table 4) and every raw frame
    # of the operator (palmpick.record), on the mission's session
    session = mission.session
    session.recorder = open_recorder(
        args.record, cfg, session.loop.bus, {"command": "demo", "seed": str(args.seed)}
    )
    if ui is not None or session.recorder is not None:
        # the operator's raw frames on the bus ("hand/frame"): the page's hand monitor and the recording
        from palmpick.record.leap_json import FRAME_TOPIC, frame_to_leap_json

        bus = mission.loop.bus
        mission.on_frame = lambda f: bus.publish(FRAME_TOPIC, f.timestamp_us, frame_to_leap_json(f))
    if ui is not None:
        mission.on_frame = _publishing_state(mission, mission.on_frame)  # the page draws the measured arm

    from palmpick.control.payloads import Payload, PickFinished, to_json

    def on_pick(topic: str, ts: int, payload: Payload) -> None:
        if isinstance(payload, PickFinished):
            _say(
                args,
                {"type": "pick", "timestamp": ts, **to_json(payload)},
                f"  pick {payload.result}, fruit held: {payload.fruit_held}",
            )

    mission.loop.bus.subscribe(on_pick)
    try:
        report = mission.run().as_json()
    except BaseException:
        if ui is not None:
            ui.close()
        raise
    finally:
        session.close_recorder()
    if not args.json:
        print(f"{'fruit':8} {'targeting s':>12} {'double tap ms':>14} {'response ms':>12} picked basket")
        for f in report["per_fruit"]:
            cells = [f["targeting_s"], f["double_tap_ms"], f["response_ms"]]
            txt = ["-" if c is None else f"{c:.3f}" if i != 1 else f"{c:.0f}" for i, c in enumerate(cells)]
            print(f"{f['fruit']:8} {txt[0]:>12} {txt[1]:>14} {txt[2]:>12} {f['picked']!s:6} {f['in_basket']}")
        print(
            f"assist {report['assist']}: picked {report['picked']}/{report['fruits']}, in the basket "
            f"{report['in_basket']}, limit violations {report['limit_violations']}, {report['sim_seconds']:.1f} s simulated in "
            f"{report['wall_seconds']:.1f} s"
        )
    emit(report) if args.json else None
    if ui is not None:
        _serve_after_mission(args, ui, mission, report)
    return 0


STATE_PERIOD_US = 50_000  # the measured arm on the bus at 20 Hz of the mission's clock, as `serve` does


def _publishing_state(mission, on_frame):
    """on_frame, and the simulated arm's measured state ("joints/state") every STATE_PERIOD_US: the page's
    3D arm, its pick phase and its joint readouts come from it (the mission itself publishes none)."""
    last = [-STATE_PERIOD_US]

    def call(frame) -> None:
        if on_frame is not None:
            on_frame(frame)
        if frame.timestamp_us - last[0] >= STATE_PERIOD_US:
            last[0] = frame.timestamp_us
            _publish_state(mission, frame.timestamp_us)

    return call


def _publish_state(mission, t_us: int) -> None:
    from palmpick.control.payloads import StateReport

    st = mission.sim.state()
    mission.loop.bus.publish(
        "joints/state",
        t_us,
        StateReport(st.joints_deg, st.pick_phase, st.picks_done, st.fruit_held, st.knife_on),
    )


def _serve_after_mission(args: argparse.Namespace, ui, mission, report: dict) -> None:
    """The page stays up after the mission, the report shown in it, until Ctrl-C, SIGTERM or --seconds:
    an operator watching it does not see it die under the pointer."""
    import signal

    _publish_state(mission, int(mission.sim.clock.now_s() * 1e6))  # where the arm parked
    ui.show_report(report)
    if not args.json:
        print(
            "palmpick demo: the mission is over; the page stays up"
            + (f" for {args.seconds:g} s" if args.seconds else " (Ctrl-C ends it)"),
            flush=True,
        )
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    try:
        done.wait(args.seconds)  # None: until a signal
    except KeyboardInterrupt:
        pass
    finally:
        ui.close()


def _port_free(port: int) -> None:
    try:
        from palmpick.hmi.server import check_port
    except ImportError:
        return  # no interface in this build: _open_interface says so
    check_port("127.0.0.1", port)


def _open_interface(args: argparse.Namespace, cfg, mission, lock):
    """The browser interface on the mission's loop, or say plainly why there is none."""
    try:
        from palmpick.hmi.live import LockedControl
        from palmpick.hmi.robot_view import (
            RobotView,
            SimFeed,
            assist_cameras,
            keepout_of,
            locked,
            scene_fields,
            sim_camera,
            sim_camera_geometry,
        )
        from palmpick.hmi.server import Extras, OperatorInterface, ServeOptions
    except ImportError as exc:
        print(
            f"palmpick demo: no browser interface in this build ({exc}); console output only", file=sys.stderr
        )
        return None
    # one renderer process for the page's camera and the assist's perception (hmi/robot_view.py SimFeed)
    feed = SimFeed(mission.sim, lock)
    render, close = sim_camera(mission.sim, lock, feed=feed)
    robot = RobotView(
        name=mission.sim.capabilities.name,
        spec="sim",  # the demo runs its own simulated mission: `palmpick serve` can switch robots
        **scene_fields(mission.scene),  # the fruit, the basket and the tree
        camera=render,
        camera_close=close,
        fruit_positions=locked(mission.sim.fruit_positions, lock),  # picked fruit move in the 3D view
        camera_geometry=sim_camera_geometry(mission.sim, lock),  # the meant fruit's ring in the picture
    )
    if mission.loop.assist is None:
        # started with the assist off: the page's Settings -> Assist still turns it on, the fruit seen by
        # perception on the simulator's cameras in the interface's renderer, only while a mode is set
        from palmpick.live_fruit import live_assist

        live_assist(mission.loop).use(*assist_cameras(feed))
    extras = Extras(robot=robot, hand_name="synthetic", keepout=keepout_of(cfg))
    ui = OperatorInterface(
        LockedControl(mission.loop, lock), mission.loop.bus, cfg, ServeOptions(port=args.port), extras
    )
    _say(args, {"type": "interface", "url": ui.url}, f"palmpick demo: the interface is at {ui.url}")
    return ui


def _other_hand(args: argparse.Namespace, cfg) -> int:
    """A live or recorded hand steering the simulated arm (on the frames' clock) or a real one (wall clock)."""
    from palmpick.session import build_session, simulated

    source: Iterable[HandFrame]
    if args.hand.startswith("replay:"):
        from palmpick.hand.sources.replay import ReplaySource

        source = ReplaySource(args.hand.split(":", 1)[1], speed=0.0 if args.headless else 1.0)
    elif args.hand == "leap" or args.hand.startswith("leap:"):
        from palmpick.hand.sources.leap_ws import LeapWebSocketSource

        source = (
            LeapWebSocketSource(args.hand[5:]) if args.hand.startswith("leap:") else LeapWebSocketSource()
        )
    else:
        raise PalmpickError(f"unknown --hand {args.hand!r} (known: synthetic, leap, leap:URL, replay:FILE)")
    from palmpick.robots.spec import open_robot

    robot = open_robot(args.robot, cfg, args.fruits, args.seed).robot
    # the simulated arm runs on the frames' clock, a real one on the wall clock (in_basket, violations:
    # the simulator's own counters, for the report)
    # the one simulated robot is the MuJoCo arm, whose basket and violation counters the report reads
    sim = cast("SimRobot | None", simulated(robot))
    loop = build_session(cfg, robot, loop_mode=args.loop_mode).loop
    _say(
        args,
        {"type": "start", "robot": robot.capabilities.name, "hand": args.hand},
        f"palmpick demo: robot {robot.capabilities.name}, hand {args.hand}",
    )
    wall0 = time.perf_counter()
    loop.start()
    t0 = None
    try:
        if loop.stop_latched:
            # The lower computer boots stopped and its stop latches (docs/protocol.md, "The stop latches"):
            # only an operator's deliberate Reset releases it, never a command's start-up. A live or recorded
            # hand has no scripted operator to press it, so the demo refuses to start, and moves nothing.
            robot.close()
            raise InputError(
                f"the robot's stop is latched ({loop.stop_cause}): press Reset stop in `palmpick serve "
                f"--robot {args.robot}` (or send `palmpick operator --send-reset` to its robot station), then "
                "run the demo again"
            )
        loop.set_collaborative(True)
        for frame in source:
            if sim is not None:
                if t0 is None:
                    t0 = frame.timestamp_us - int(sim.clock.now_s() * 1e6)
                t = (frame.timestamp_us - t0) / 1e6
                if t > sim.clock.now_s():
                    sim.advance_to(t)
            loop.on_frame(frame)
    except KeyboardInterrupt:
        pass
    finally:
        close = getattr(source, "close", None)
        if close:
            close()
    loop.park()
    picks = [p for p in loop.picks if p.accepted]
    done = [p for p in picks if p.result == "done" and p.fruit_held]
    report = {
        "fruits": args.fruits if sim else None,
        "picked": len(done),
        "in_basket": sum(sim.in_basket()) if sim else None,
        "limit_violations": loop.stats.limit_violations + (sum(sim.violations.values()) if sim else 0),
        "sim_seconds": round(sim.clock.now_s(), 3) if sim else None,
        "wall_seconds": round(time.perf_counter() - wall0, 3),
        "per_fruit": [
            {
                "targeting_s": round(p.targeting_s, 3),
                "double_tap_ms": round(p.double_tap_ms, 1),
                "response_ms": None if p.response_ms is None else round(p.response_ms, 3),
                "picked": p in done,
            }
            for p in picks
        ],
    }
    emit(report) if args.json else print(report)
    robot.close()
    return 0
