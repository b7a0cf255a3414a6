"""Building a session: the control loop on a robot, with the robot's clock, its recorder and the taps on
its traffic, wired the same way for `palmpick demo` (its synthetic mission too: mission/harvest.py),
`palmpick serve` (hmi/live.py) and `palmpick robot-station` (remote/robot_station.py).

The robot says what it is (robots/base.py `Capabilities`): a simulated arm runs its own clock, which moves
only when advanced, so the loop's clock is the robot's and waiting means letting the physics run; a real arm
runs by itself on the host's monotonic clock. A robot on the lower computer's line protocol shows its lines
("serial/tx", "serial/rx") through the link's `on_line` callback. Each command's acknowledgement
("joints/ack", Table 4's response time) the loop publishes itself.

A live session's picking assist gets its fruit from live_fruit.py's `LiveFruit`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, cast

from palmpick.config import RobotConfig
from palmpick.control.clock import Clock, WallClock
from palmpick.control.events import EventBus
from palmpick.link.transport import Direction, SerialLink
from palmpick.robots.base import Robot, SimulatedRobot

if TYPE_CHECKING:
    from palmpick.assist import FruitSource
    from palmpick.control.loop import ControlLoop, LoopMode
    from palmpick.record.mcap_writer import SessionRecorder
    from palmpick.signal.chain import FilterChain
    from palmpick.track import Detector

Wait = Callable[[float], None]


class LineRobot(Protocol):
    """A robot that declares `serial_lines`: it talks the lower computer's line protocol over `link`."""

    link: SerialLink


class Stamp:
    """The device timestamp of the frame being run: lines and events from outside the loop (the serial
    link's, the connection's) are timed with it, as the loop's own events are."""

    us = 0


def simulated(robot: Robot | None) -> SimulatedRobot | None:
    """The robot as a simulated one, when it declares its own clock; else None."""
    if robot is not None and robot.capabilities.clock == "simulated":
        return cast(SimulatedRobot, robot)
    return None


def clock_for(robot: Robot | None) -> tuple[Clock, Wait | None]:
    """The loop's clock and its way to wait for a robot: the simulator's (waiting = advancing the physics)
    or the wall clock (waiting = sleeping: None, the loop's default)."""
    sim = simulated(robot)
    if sim is not None:
        return sim.clock, lambda dt: sim.advance_to(sim.clock.now_s() + dt)
    return WallClock(), None


def watch_serial(robot: Robot, publish: Callable[[str, int, dict[str, Any]], None], stamp: Stamp) -> None:
    """Publish every line the host sends to the lower computer ("serial/tx") and reads back ("serial/rx"),
    for the page's sent/received areas (paper 2.8.3) and the recording. No-op for other robots."""
    if not robot.capabilities.serial_lines:
        return
    link = cast(LineRobot, robot).link  # declared by capabilities.serial_lines

    def on_line(direction: Direction, line: str) -> None:
        publish(f"serial/{direction}", stamp.us, {"line": line})

    link.on_line = on_line


def open_recorder(
    path: str | Path | None, cfg: RobotConfig, bus: EventBus, metadata: dict[str, str] | None = None
) -> SessionRecorder | None:
    """The session's MCAP recorder on the loop's bus (None: not recorded)."""
    if not path:
        return None
    from palmpick.record.mcap_writer import SessionRecorder  # mcap only where a session is recorded

    recorder = SessionRecorder(path, cfg, extra_metadata=metadata)
    recorder.attach(bus)
    return recorder


@dataclass
class Session:
    """A loop on its robot (None: none connected yet), its recorder, and the stamp of the running frame."""

    config: RobotConfig
    loop: ControlLoop
    robot: Robot | None
    recorder: SessionRecorder | None = None
    stamp: Stamp = field(default_factory=Stamp)

    def close_recorder(self, remove: bool = False) -> None:
        """Close the recording; `remove`: the session never ran, leave no empty file behind."""
        if self.recorder is not None:
            self.recorder.close()
            if remove:
                Path(self.recorder.path).unlink(missing_ok=True)


def build_session(
    cfg: RobotConfig,
    robot: Robot | None,
    *,
    record: str | Path | None = None,
    metadata: dict[str, str] | None = None,
    loop_mode: LoopMode = "stream",
    filter: FilterChain | None = None,
    trigger: Detector | None = None,
    bus: EventBus | None = None,
    wait: Wait | None = None,
    fruit: FruitSource | None = None,
) -> Session:
    """The loop on `robot` with the robot's clock, the recorder (when `record` names a file) and the serial
    tap. `filter` / `trigger`: the frame path's stages when not the config's (the remote robot station's).
    `bus`: the loop's event bus when the caller made it first (else a new one). `wait`: how the loop waits
    when it is not the robot's own way (the synthetic mission's: the physics runs on, and a watched run also
    lets the wall clock pass). `fruit`: where the picking assist sees the fruit (palmpick.assist; the
    synthetic mission's simulated cameras): the assist is wired into the loop (docs/assist.md); without it
    the loop has none and its assist modes change nothing."""
    # the loop (numba's keep-out kernel, the compiled IK) loads when a session is built, not when a command
    # module is imported (`palmpick --help` stays fast)
    from palmpick.control.loop import ControlLoop

    clock, robot_wait = clock_for(robot)
    loop = ControlLoop(
        cfg,
        robot,  # type: ignore[arg-type]  # None: the session starts with no robot (`serve --robot none`)
        clock,
        bus=bus,
        loop_mode=loop_mode,
        wait=wait if wait is not None else robot_wait,
        filter=filter,
        trigger=trigger,
    )
    if fruit is not None:
        from palmpick.assist import attach

        attach(loop, fruit)
    session = Session(cfg, loop, robot)
    session.recorder = open_recorder(record, cfg, loop.bus, metadata)
    if robot is not None:
        watch_serial(robot, loop.bus.publish, session.stamp)
    return session
