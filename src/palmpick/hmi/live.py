"""A live session behind the interface: robot + hand source + control loop + recorder + page.

`palmpick serve` builds one; `palmpick demo` (control's command) may build its own loop and call
`palmpick.hmi.serve_loop()` instead. The runner thread takes each frame of the hand source, lets the
simulator catch up with the wall clock (a real arm runs by itself), and runs the frame through the loop.
Every LoopControl request from the page takes the same lock, so a mode change or a stop never lands in
the middle of a frame. The runner also publishes the measured joints ("joints/state") at `state_hz`, so
the page and the recording see the arm between picks too.

Robots and hands are named as DESIGN.md's CLI says (`--robot sim | serial:PORT`, `--hand dragged |
synthetic | leap | replay:FILE`); an unknown name or a missing device is an error that names it, never a
silent switch to something else.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from palmpick.config import RobotConfig
from palmpick.errors import DeviceNotFound, PalmpickError
from palmpick.hand.frame import HandFrame
from palmpick.hmi.drag_hand import DraggedHand
from palmpick.hmi.server import Extras, OperatorInterface, ServeOptions
from palmpick.record.leap_json import RecordedSource
from palmpick.record.mcap_writer import SessionRecorder

log = logging.getLogger(__name__)

HANDS = ("dragged", "synthetic", "leap", "replay:FILE")
ROBOTS = ("sim", "serial:PORT")


class LockedControl:
    """LoopControl of `loop`, each call under `lock` (the runner holds it while a frame runs)."""

    def __init__(self, loop: Any, lock: threading.RLock) -> None:
        self._loop, self._lock = loop, lock

    def set_mode(self, mode: str) -> None:
        with self._lock:
            self._loop.set_mode(mode)

    def set_collaborative(self, on: bool) -> None:
        with self._lock:
            self._loop.set_collaborative(on)

    def emergency_stop(self) -> None:
        with self._lock:
            self._loop.emergency_stop()

    def set_setting(self, key: str, value: Any) -> None:
        with self._lock:
            self._loop.set_setting(key, value)

    def snapshot(self) -> dict[str, Any]:
        with self._lock:
            return self._loop.snapshot()


def open_hand(spec: str) -> Any:
    if spec == "dragged":
        return DraggedHand()
    if spec.startswith("replay:"):
        from palmpick.hand.sources.replay import ReplaySource

        return ReplaySource(spec.split(":", 1)[1], speed=1.0)
    if spec == "leap" or spec.startswith("leap:"):  # leap, or leap:ws://host:port
        from palmpick.hand.sources.leap_ws import LeapWebSocketSource

        return LeapWebSocketSource(spec[5:]) if spec.startswith("leap:") else LeapWebSocketSource()
    if spec == "synthetic":
        try:
            from palmpick.hand.sources.synthetic import SyntheticOperator  # noqa: F401
        except ImportError as exc:
            raise PalmpickError("--hand synthetic: the synthetic operator is not in this build") from exc
        raise PalmpickError("--hand synthetic needs the robot's scene: use `palmpick demo`")
    raise PalmpickError(f"unknown --hand {spec!r} (known: {', '.join(HANDS)})")


def open_robot(spec: str, cfg: RobotConfig, fruits: int, seed: int) -> tuple[Any, Extras]:
    if spec == "sim":
        from palmpick.control.clock import SimClock
        from palmpick.robots.sim.robot import SimRobot
        from palmpick.robots.sim.scene import make_scene

        scene = make_scene(cfg, fruits, seed)
        robot = SimRobot(cfg, scene, SimClock())
        b = scene.basket
        extras = Extras(
            robot_name="sim (MuJoCo)",
            fruits=tuple((f.name, tuple(f.position_m), f.radius_m) for f in scene.fruits),
            basket=(
                (b.centre_m[0], b.centre_m[1], b.floor_z_m + b.height_m / 2),
                (b.inner_m, b.inner_m, b.height_m),
            ),
        )
        return robot, extras
    if spec.startswith("serial:"):
        port = spec.split(":", 1)[1]
        if not Path(port).exists():
            raise DeviceNotFound(f"--robot {spec}: no serial port {port}")
        try:
            from palmpick.robots.lower.robot import LowerRobot
        except ImportError as exc:
            raise DeviceNotFound(f"--robot {spec}: the lower-computer backend is not in this build") from exc
        return LowerRobot(port, cfg), Extras(robot_name=f"lower computer on {port}")
    raise PalmpickError(f"unknown --robot {spec!r} (known: {', '.join(ROBOTS)})")


class FrameStamp:
    """The device timestamp of the frame being run: serial lines belong to it (DESIGN.md event times)."""

    us = 0


def tap_serial(link: Any, publish: Any, stamp: FrameStamp) -> None:
    """Publish every line the host writes to the lower computer ("serial/tx") and reads back ("serial/rx"),
    for the page's sent/received areas (paper 2.8.3) and the session. It wraps the two byte-level methods
    of palmpick.link.transport.SerialLink on this one object; the link itself is not changed."""
    write, readline = link._write, link._readline  # noqa: SLF001 - the only place whole lines pass

    def _write(data: bytes) -> None:
        write(data)
        publish("serial/tx", stamp.us, {"line": data.decode("ascii", "replace").rstrip("\r\n")})

    def _readline(deadline: float) -> bytes | None:
        line = readline(deadline)
        if line:
            publish("serial/rx", stamp.us, {"line": line.decode("ascii", "replace").rstrip("\r\n")})
        return line

    link._write, link._readline = _write, _readline  # noqa: SLF001


def _keepout(cfg: RobotConfig) -> tuple:
    safety = getattr(cfg, "safety", None)
    return tuple((b.name, tuple(b.min_m), tuple(b.max_m)) for b in getattr(safety, "keepout", ()))


@dataclass
class LiveSession:
    config: RobotConfig
    robot: Any
    loop: Any
    source: Iterable[HandFrame]
    interface: OperatorInterface
    recorder: SessionRecorder | None
    lock: threading.RLock
    stamp: FrameStamp
    state_hz: float = 20.0

    def __post_init__(self) -> None:
        self._stop = threading.Event()
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="palmpick-runner", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        sim = hasattr(self.robot, "advance_to")
        t0, sim0 = time.monotonic(), self.loop.clock.now_s()
        next_state = 0.0
        try:
            for frame in self.source:
                if self._stop.is_set():
                    break
                self.stamp.us = frame.timestamp_us
                with self.lock:
                    if sim:
                        self.robot.advance_to(sim0 + time.monotonic() - t0)
                    self.loop.on_frame(frame)
                    now = time.monotonic()
                    if now >= next_state:
                        next_state = now + 1.0 / self.state_hz
                        st = self.robot.state()
                        self.loop.bus.publish(
                            "joints/state",
                            frame.timestamp_us,
                            {
                                "joints_deg": list(st.joints_deg),
                                "pick_phase": st.pick_phase,
                                "picks_done": st.picks_done,
                                "fruit_held": st.fruit_held,
                                "knife_on": st.knife_on,
                            },
                        )
        except BaseException as exc:  # noqa: BLE001 - reported by wait()/close(), the arm is stopped
            self.error = exc
            log.exception("the runner stopped")
            try:
                self.loop.emergency_stop()
            except Exception:  # noqa: BLE001
                log.exception("emergency stop after a runner failure failed too")

    def alive(self) -> bool:
        return self._thread.is_alive()

    def close(self, park: bool = True) -> None:
        self._stop.set()
        close_src = getattr(self.source, "close", None)
        if close_src is not None:
            close_src()
        self._thread.join(timeout=5.0)
        self.interface.close()
        if park and self.error is None and hasattr(self.robot, "advance_to"):
            with self.lock:
                self.loop.park(timeout_s=5.0)
        if self.recorder is not None:
            self.recorder.close()
        self.robot.close()


def start_live(
    cfg: RobotConfig,
    robot_spec: str = "sim",
    hand_spec: str = "dragged",
    options: ServeOptions | None = None,
    record: str | Path | None = None,
    fruits: int = 6,
    seed: int = 1,
) -> LiveSession:
    from palmpick.control.loop import ControlLoop

    options = options or ServeOptions()
    options.policy()  # a public host without a token fails here, before any device is opened
    robot, extras = open_robot(robot_spec, cfg, fruits, seed)
    source = open_hand(hand_spec)
    if hasattr(
        robot, "advance_to"
    ):  # the simulator: waiting means letting the physics run (park, stop-and-wait)
        loop = ControlLoop(
            cfg, robot, robot.clock, wait=lambda dt: robot.advance_to(robot.clock.now_s() + dt)
        )
    else:
        loop = ControlLoop(cfg, robot, _wall_clock())
    recorder = (
        SessionRecorder(record, cfg, extra_metadata={"robot": robot_spec, "hand": hand_spec})
        if record
        else None
    )
    if recorder is not None:
        loop.bus.subscribe(recorder)
    # every raw frame goes on the bus as "hand/frame": the page's hand monitor and the recording use it
    source_for_loop: Iterable[HandFrame] = RecordedSource(source, loop.bus.publish)
    lock = threading.RLock()
    stamp = FrameStamp()
    if hasattr(robot, "link"):  # the lower computer: show and record the line protocol's traffic
        tap_serial(robot.link, loop.bus.publish, stamp)
    from palmpick.record.acks import tap_acks

    tap_acks(loop, robot)  # each command's acknowledgement time ("joints/ack"), for Table 4
    loop.start()
    camera = _sim_camera(robot, lock) if robot_spec == "sim" else None
    extras = Extras(
        robot_name=extras.robot_name,
        hand_name=getattr(source, "name", hand_spec),
        fruits=extras.fruits,
        basket=extras.basket,
        keepout=_keepout(cfg),
        camera=camera[0] if camera else None,
        camera_close=camera[1] if camera else None,
        dragged_hand=source if isinstance(source, DraggedHand) else None,
        fruit_positions=_locked(robot.fruit_positions, lock) if hasattr(robot, "fruit_positions") else None,
    )
    ui = OperatorInterface(LockedControl(loop, lock), loop.bus, cfg, options, extras)
    return LiveSession(cfg, robot, loop, source_for_loop, ui, recorder, lock, stamp)


def _locked(fn, lock: threading.RLock):
    def call():
        with lock:
            return fn()

    return call


def _wall_clock():
    from palmpick.control.clock import WallClock

    return WallClock()


def _sim_camera(robot: Any, lock: threading.RLock):
    """The simulator's gripper camera, rendered in the page's refresh thread (the GL context's thread)."""
    holder: dict[str, Any] = {}

    def render():
        if "error" in holder:
            return None
        try:
            if "cam" not in holder:
                from palmpick.robots.sim.camera import SimCamera

                holder["cam"] = SimCamera(robot.model)
            import copy

            with lock:  # copy the state under the lock, render the copy outside it: the arm never waits
                data = copy.copy(robot.data)
            return holder["cam"].render(data, "gripper_cam")
        except RuntimeError as exc:
            holder["error"] = exc
            log.warning("no camera view: %s", exc)
            return None

    def close() -> None:
        cam = holder.pop("cam", None)
        if cam is not None:
            cam.close()

    return render, close
