"""A live session behind the interface: robot + hand source + control loop + recorder + page.

`palmpick serve` builds one; `palmpick demo` (control's command) may build its own loop and call
`palmpick.hmi.server.serve_loop()` instead. The runner thread takes each frame of the hand source, lets the
simulator catch up with the wall clock (a real arm runs by itself), and runs the frame through the loop.
Every LoopControl request from the page takes the same lock, so a mode change or a stop never lands in
the middle of a frame. The picking assist sees the fruit through the connected robot's cameras
(live_fruit.py LiveFruit; on the simulator, its tree and gripper cameras rendered by the page camera's own
renderer, robot_view.py SimFeed); a real arm has none, and the page and the log say so. The runner also publishes the measured joints ("joints/state") at `state_hz`, so
the page and the recording see the arm between picks too.

Robots and hands are named as the CLI names them (docs/architecture.md) (`--robot sim | serial:PORT | dynamixel:PORT`, `--hand
dragged | synthetic | leap | replay:FILE`); an unknown name or a missing device is an error that names it,
never a silent switch to something else.

The robot can change while the session runs (the Communication panel's Connect and Disconnect, paper
2.8.3): the new robot is opened and connected outside the lock (the old one keeps running, the emergency
stop stays in reach), then, under the lock, the old one is stopped (knife off, hold) and the loop attaches
the new one stopped, its gate restarted from the new arm's measured pose. A robot that fails mid-session
(a board unplugged) is detached the same way and the page says so; the session and its recording go on.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

from palmpick.config import RobotConfig
from palmpick.control.modes import Mode
from palmpick.control.payloads import Connection, ConnectionKind, StateReport
from palmpick.errors import PalmpickError
from palmpick.hand.frame import HandFrame
from palmpick.hmi.drag_hand import DraggedHand
from palmpick.hmi.locked_control import LockedControl
from palmpick.hmi.robot_view import RobotView, SharedCamera, SimFeed, assist_cameras, keepout_of, view_of
from palmpick.hmi.server import Extras, OperatorInterface, ServeOptions
from palmpick.link.codec import LinkError
from palmpick.live_fruit import LiveFruit
from palmpick.record.leap_json import RecordedSource
from palmpick.record.mcap_writer import SessionRecorder
from palmpick.robots.base import Robot
from palmpick.robots.spec import ROBOTS, OpenedRobot, RobotSpec, open_robot, parse_robot_spec
from palmpick.session import Stamp, build_session, clock_for, simulated, watch_serial

if TYPE_CHECKING:
    from palmpick.control.loop import ControlLoop

log = logging.getLogger(__name__)

HANDS = ("dragged", "synthetic", "leap", "replay:FILE")
NO_ROBOT = "none"  # `palmpick serve --robot none`: the page starts with nothing connected
NO_CAMERA = "no robot connected: no camera"
__all__ = ["ROBOTS", "LiveSession", "LockedControl", "open_hand", "start_live"]


def open_hand(spec: str) -> Iterable[HandFrame]:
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


# what a robot raises when its device fails under it (a board unplugged, a bus gone): the session detaches
# it and goes on; anything else is a bug, and stops the runner
try:
    from palmpick.robots.dynamixel.sdk_bus import BusError as _BusError
except ImportError:  # pragma: no cover - a build without dynamixel-sdk

    class _BusError(PalmpickError):  # type: ignore[no-redef]
        pass


ROBOT_FAILURES = (LinkError, _BusError, OSError)


class LiveSession:
    """The runner thread, the robot it drives now, and the switch between robots."""

    def __init__(
        self,
        config: RobotConfig,
        loop: ControlLoop,
        source: Iterable[HandFrame],
        recorder: SessionRecorder | None,
        opened: OpenedRobot | None,
        *,
        fruits: int = 6,
        seed: int = 1,
        camera_spec: str = "auto",
        state_hz: float = 20.0,
        stamp: Stamp | None = None,
        fruit: LiveFruit | None = None,
    ) -> None:
        self.config, self.loop, self.source, self.recorder = config, loop, source, recorder
        # the picking assist's fruit (session.py): the connected robot's cameras, or why there are none
        self.fruit = fruit
        self._feed: SimFeed | None = None
        self.fruits, self.seed, self.state_hz = fruits, seed, state_hz
        self.camera = SharedCamera(camera_spec)
        self.lock = threading.RLock()
        self.stamp = stamp if stamp is not None else Stamp()
        self.interface: OperatorInterface | None = None
        self.error: BaseException | None = None
        self._switching = threading.Lock()  # one Connect / Disconnect at a time
        self._stop = threading.Event()
        self._opened: OpenedRobot | None = None
        self._sim_sync: tuple[float, float] | None = None
        # (the runner stamps each frame it runs: the acks and serial lines are timed with it)
        if opened is not None:  # (None: `--robot none`, the operator connects one from the page)
            self._install(opened)
        self._thread = threading.Thread(target=self._run, name="palmpick-runner", daemon=True)

    # -- the robot ---------------------------------------------------------------------------------------
    @property
    def robot(self) -> Robot | None:
        return None if self._opened is None else self._opened.robot

    @property
    def spec(self) -> RobotSpec | None:
        return None if self._opened is None else self._opened.spec

    def connected(self) -> bool:
        return self._opened is not None

    def _feed_for(self, opened: OpenedRobot) -> SimFeed | None:
        """The simulator's cameras of `opened` (the page's and the assist's, one renderer), None for a
        real arm."""
        if opened.scene is None:
            return None
        return SimFeed(opened.robot, self.lock)  # type: ignore[arg-type]  # a scene's robot is the sim

    def _install(self, opened: OpenedRobot, feed: SimFeed | None = None) -> None:
        """Make `opened` the session's robot (the caller holds the lock or the runner has not started)."""
        robot = opened.robot
        watch_serial(robot, self.loop.bus.publish, self.stamp)  # the lower computer's lines, if it talks so
        self._opened = opened
        old_feed, self._feed = self._feed, feed if feed is not None else self._feed_for(opened)
        if self.fruit is not None:
            self.fruit.use(*assist_cameras(self._feed))
        if old_feed is not None and old_feed is not self._feed:
            old_feed.close()
        # the simulator runs on its own clock, kept level with the wall clock frame by frame
        sim = simulated(robot)
        self._sim_sync = None if sim is None else (time.monotonic(), sim.clock.now_s())

    def view(self) -> RobotView:
        if self._opened is None:
            return RobotView(camera_note=NO_CAMERA)
        return view_of(self._opened, self.lock, self.camera, self._feed)

    def connect(self, text: str, baud: int | None = None) -> str:
        """Drive the robot `text` names (`sim`, a port, `serial:PORT`, `dynamixel:PORT`) from now on.

        Refused, changing nothing, while a pick runs, while another switch is under way, or when the new
        robot cannot be opened or does not answer; the old robot then keeps running."""
        spec = parse_robot_spec(text, baud)
        if not self._switching.acquire(blocking=False):
            raise PalmpickError("a connection change is already under way")
        try:
            self._refuse_during_pick("connect")
            if self._opened is not None and str(self._opened.spec) == str(spec):
                return f"connected: {self._opened.robot.capabilities.name} (already)"
            reopen = self._opened is not None and spec.port and self._opened.spec.port == spec.port
            if reopen:
                self._release("disconnected")  # a port is opened once: let go of it first
            try:
                new = open_robot(spec, self.config, self.fruits, self.seed)
            except PalmpickError as exc:
                if reopen:
                    raise _after_reopen(exc, spec) from exc
                raise
            feed = self._feed_for(new)
            try:
                state = new.robot.connect()
                view = view_of(new, self.lock, self.camera, feed)
            except BaseException as exc:
                if feed is not None:
                    feed.close()
                new.robot.close()
                if reopen and isinstance(exc, PalmpickError):
                    raise _after_reopen(exc, spec) from exc
                raise
            with self.lock:
                try:
                    self._refuse_during_pick("connect")
                except PalmpickError:
                    if feed is not None:
                        feed.close()
                    new.robot.close()
                    raise
                old = self._opened
                if old is not None:
                    _stop_quietly(old.robot)
                self._install(new, feed)
                self.loop.attach(new.robot, state, *clock_for(new.robot))
                self._event("connected", new)
            if old is not None:
                _close_quietly(old.robot)
            self._show(view)
            return f"connected: {new.robot.capabilities.name}"
        finally:
            self._switching.release()

    def disconnect(self) -> str:
        """Stop the robot (knife off, hold), let go of its port; the page and the recording go on."""
        if not self._switching.acquire(blocking=False):
            raise PalmpickError("a connection change is already under way")
        try:
            if self._opened is None:
                return "not connected"
            self._refuse_during_pick("disconnect")
            return self._release("disconnected")
        finally:
            self._switching.release()

    def _release(self, why: ConnectionKind, detail: str = "", only: Robot | None = None) -> str:
        with self.lock:
            old = self._opened
            if old is None or (only is not None and old.robot is not only):
                return "not connected"  # (a robot lost after the operator switched away from it)
            if why != "lost":  # a board that is gone cannot hear a stop: its own watchdog holds its arm
                _stop_quietly(old.robot)
            self._opened, self._sim_sync = None, None
            if self.fruit is not None:
                self.fruit.use(None, None, "no robot connected")
            feed, self._feed = self._feed, None
            self.loop.detach(why)
            self._event(why, old, detail)
        if feed is not None:
            feed.close()
        _close_quietly(old.robot)
        self._show(
            RobotView(name=f"not connected ({why}{': ' + detail if detail else ''})", camera_note=NO_CAMERA)
        )
        return f"{why}: {old.robot.capabilities.name}"

    def _refuse_during_pick(self, what: str) -> None:
        if self._opened is not None and self.loop.modes.mode == Mode.DROP:
            raise PalmpickError(f"{what}: a pick is running: wait for it to end, or press the emergency stop")

    def _event(self, event: ConnectionKind, opened: OpenedRobot, detail: str = "") -> None:
        payload = Connection(event, str(opened.spec), opened.robot.capabilities.name, detail or None)
        self.loop.bus.publish("connection", self.stamp.us, payload)

    def _show(self, view: RobotView) -> None:
        if self.interface is not None:
            self.interface.robot_changed(view)

    # -- the runner ----------------------------------------------------------------------------------
    def start(self, interface: OperatorInterface) -> LiveSession:
        self.interface = interface
        self._thread.start()
        return self

    def _run(self) -> None:
        next_state = 0.0
        try:
            for frame in self.source:
                if self._stop.is_set():
                    break
                self.stamp.us = frame.timestamp_us
                lost: BaseException | None = None
                with self.lock:
                    robot = self.robot
                    if robot is None:
                        continue  # the frame is on the bus already ("hand/frame"): the page still shows it
                    try:
                        sim = simulated(robot)
                        if self._sim_sync is not None and sim is not None:
                            t0, sim0 = self._sim_sync
                            sim.advance_to(sim0 + time.monotonic() - t0)
                        self.loop.on_frame(frame)
                        now = time.monotonic()
                        if now >= next_state:
                            next_state = now + 1.0 / self.state_hz
                            self._publish_state(robot, frame.timestamp_us)
                    except ROBOT_FAILURES as exc:
                        lost = exc
                if lost is not None:
                    log.error("the robot failed: %s; it is detached (Connect to go on)", lost)
                    self._release("lost", str(lost), only=robot)
        except BaseException as exc:  # noqa: BLE001 - reported by wait()/close(), the arm is stopped
            self.error = exc
            log.exception("the runner stopped")
            try:
                with self.lock:
                    if self.robot is not None:
                        self.loop.emergency_stop()
            except Exception:  # noqa: BLE001
                log.exception("emergency stop after a runner failure failed too")

    def _publish_state(self, robot: Robot, t_us: int) -> None:
        st = robot.state()
        self.loop.bus.publish(
            "joints/state",
            t_us,
            StateReport(st.joints_deg, st.pick_phase, st.picks_done, st.fruit_held, st.knife_on),
        )

    def alive(self) -> bool:
        return self._thread.is_alive()

    def close(self, park: bool = True) -> None:
        self._stop.set()
        close_src = getattr(self.source, "close", None)
        if close_src is not None:
            close_src()
        if self._thread.ident is not None:  # (never started: the page could not be served)
            self._thread.join(timeout=5.0)
        if self.interface is not None:
            self.interface.close()
        robot = self.robot
        if park and self.error is None and simulated(robot) is not None:
            with self.lock:
                self.loop.park(timeout_s=5.0)
        if self.fruit is not None:
            self.fruit.close()
        if self._feed is not None:
            self._feed.close()
        if self.recorder is not None:
            self.recorder.close()
        if robot is not None:
            robot.close()
        self.camera.close()


def _after_reopen(exc: PalmpickError, spec: RobotSpec) -> PalmpickError:
    return PalmpickError(f"{exc} (the connection to {spec.port} was closed to reopen it: not connected now)")


def _stop_quietly(robot: Robot) -> None:
    try:
        robot.stop()  # knife off first, then hold (every backend's stop)
    except Exception as exc:  # noqa: BLE001 - a robot that cannot be stopped is let go all the same
        log.warning("stopping %s failed: %s", robot.capabilities.name, exc)


def _close_quietly(robot: Robot) -> None:
    try:
        robot.close()
    except Exception:  # noqa: BLE001
        log.exception("closing %s failed", robot.capabilities.name)


def start_live(
    cfg: RobotConfig,
    robot_spec: str = "sim",
    hand_spec: str = "dragged",
    options: ServeOptions | None = None,
    record: str | Path | None = None,
    fruits: int = 6,
    seed: int = 1,
    camera_spec: str = "auto",
) -> LiveSession:
    options = options or ServeOptions()
    options.policy()  # a public host without a token fails here, before any device is opened
    opened = None if robot_spec == NO_ROBOT else open_robot(robot_spec, cfg, fruits, seed)
    source = open_hand(hand_spec)
    # the picking assist sees the fruit through the connected robot's cameras (LiveSession._install)
    fruit = LiveFruit(cfg)
    session = build_session(
        cfg,
        None if opened is None else opened.robot,
        record=record,
        metadata={"robot": robot_spec, "hand": hand_spec},
        fruit=fruit,
    )
    loop, recorder = session.loop, session.recorder
    loop.bus.subscribe(
        fruit.on_event
    )  # an assist mode set on a robot without a fruit source: the log says so
    # every raw frame goes on the bus as "hand/frame": the page's hand monitor and the recording use it
    source_for_loop: Iterable[HandFrame] = RecordedSource(source, loop.bus.publish)
    live = LiveSession(
        cfg,
        loop,
        source_for_loop,
        recorder,
        opened,
        fruits=fruits,
        seed=seed,
        camera_spec=camera_spec,
        stamp=session.stamp,
        fruit=fruit,
    )
    if opened is None:
        loop.detach("not connected")  # stopped; mode requests are refused until a robot is connected
    else:
        loop.start()
        live._event("connected", opened)  # noqa: SLF001 - the session's first robot, in the recording too
    extras = Extras(
        robot=live.view(),
        hand_name=getattr(source, "name", hand_spec),
        keepout=keepout_of(cfg),
        dragged_hand=source if isinstance(source, DraggedHand) else None,
        connect=live.connect,
        disconnect=live.disconnect,
    )
    try:
        ui = OperatorInterface(LockedControl(loop, live.lock, live.connected), loop.bus, cfg, options, extras)
    except BaseException:  # a taken port: let go of the robot, the hand and the recording before saying so
        live.close(park=False)
        raise
    return live.start(ui)
