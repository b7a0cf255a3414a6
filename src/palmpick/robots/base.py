"""The Robot protocol: what the control loop needs of any arm, simulated or real.

Joint angles are always D-H degrees (eq. 1); each backend converts to its servos' units with the robot
config's calibration. Backends never fall back to another backend: a missing device is DeviceNotFound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import TYPE_CHECKING, Literal, Protocol, runtime_checkable

from palmpick.errors import PalmpickError

if TYPE_CHECKING:
    from palmpick.arm.model import ArmModel


class PickPhase(StrEnum):
    """The pick sequence's phases, named as the lower computer names them on the wire (firmware/core/
    harvest.hpp `Phase`, `phase_name` in harvest.cpp; the `A` line of docs/protocol.md) and in order.
    A StrEnum: each member is its wire string, so JSON, MCAP and the line protocol carry it unchanged."""

    IDLE = "idle"
    CLOSING = "closing"
    CUTTING = "cutting"
    TWISTING = "twisting"
    CARRYING = "carrying"
    RELEASING = "releasing"
    RETURNING = "returning"
    DONE = "done"
    ABORTED = "aborted"


PICK_PHASES: tuple[str, ...] = tuple(p.value for p in PickPhase)
# no pick running: the phases from which a new pick may start, and in which a running one has ended
PICK_AT_REST: frozenset[str] = frozenset({PickPhase.IDLE, PickPhase.DONE, PickPhase.ABORTED})


@dataclass(frozen=True)
class ServoState:
    id: int
    position_deg: float  # D-H angle of its joint
    moving: bool = False
    error_bits: int = 0  # Protocol 1.0 status error byte: bit 2 overheating, bit 5 overload, ...
    load_pct: float | None = None
    temperature_c: float | None = None
    voltage_v: float | None = None


@dataclass(frozen=True)
class RobotState:
    time_s: float  # the backend's clock (sim time for the simulator, host monotonic for real arms)
    joints_deg: tuple[float, float, float, float]
    servos: tuple[ServoState, ...] = ()
    pick_phase: str = "idle"
    picks_done: int = 0
    fruit_held: bool | None = None  # None where the robot cannot tell
    knife_on: bool = False
    errors: tuple[str, ...] = field(default=())
    # The robot's own stop is latched: nothing moves until reset_stop() (the lower computer's flag 20, set
    # at its boot and by a stop; the host-side backends' latch, set by stop()).
    stopped: bool = False


@dataclass(frozen=True)
class Ack:
    """The acknowledgement of a command: the lower computer's feedback in the paper's loop (Fig. 11)."""

    seq: int
    joints_deg: tuple[float, float, float, float]
    error_bits: tuple[int, ...] = ()
    response_s: float = 0.0  # command sent -> acknowledgement received


class RobotStopped(PalmpickError):
    """The robot refused a motion command because its stop is latched; only reset_stop() releases it."""


ClockKind = Literal["simulated", "wall"]


@dataclass(frozen=True)
class Capabilities:
    """What a backend declares about itself; the session builder (session.py) wires a session by these,
    never by probing the robot object's attributes."""

    can_pick: bool  # the direct Dynamixel bus has no knife nor PWM servos: it cannot pick
    reports_fruit_held: bool
    name: str
    # "simulated": the robot runs its own clock (`clock`, `advance_to(t_s)`: the physics runs only when
    # advanced); "wall": a real arm, running by itself on the host's monotonic clock
    clock: ClockKind = "wall"
    camera: bool = False  # the robot renders its own camera (the simulator's); else a capture device, if any
    # the robot talks the lower computer's line protocol over `link` (link/transport.py SerialLink): its
    # lines (commands, acks, state) can be observed with the link's on_line callback
    serial_lines: bool = False


@runtime_checkable
class Robot(Protocol):
    capabilities: Capabilities

    def connect(self) -> RobotState: ...

    def command_joints(self, joints_deg: tuple[float, float, float, float], speed_deg_s: float) -> Ack:
        """Move toward joint targets at most at speed_deg_s per joint; returns when acknowledged."""
        ...

    def state(self) -> RobotState: ...

    def start_pick(self, return_deg: tuple[float, float, float, float] | None = None) -> None:
        """Run the pick sequence (close, cut, twist, carry, open, return). Progress shows in state().

        The sequence's parameters are the robot config's [pick] section (control/pick_config.py); return_deg
        is the ready pose to come back to (the loop computes it by the ready rule); None: where the pick began.
        """
        ...

    def stop(self) -> None:
        """Emergency stop: knife off first, then hold every joint where it is. Latches: every later motion
        command is refused (RobotStopped, or a refused ack) until reset_stop()."""
        ...

    def reset_stop(self) -> None:
        """Reset the latched stop: moves nothing, the arm keeps holding where it is. Called only on an
        operator's explicit Reset (control/loop.py ControlLoop.reset), never by a reconnect or a retry."""
        ...

    def close(self) -> None: ...


class SimulatedClock(Protocol):
    def now_s(self) -> float: ...


@runtime_checkable
class SimulatedRobot(Robot, Protocol):
    """A robot that declares `clock = "simulated"`: it runs on its own clock, which moves only when
    advanced (the MuJoCo arm)."""

    clock: SimulatedClock

    def advance_to(self, t_s: float) -> None: ...


def checked_command(arm: ArmModel, joints_deg, speed_deg_s: float) -> list[float]:
    """What every real backend checks before it sends anything: 4 finite D-H angles inside the arm's limits
    and a positive speed. The safety gate upstream already keeps commands inside; this is the last line."""
    q = [float(x) for x in joints_deg]
    if len(q) != 4 or not all(math.isfinite(x) for x in q):
        raise ValueError(f"joint targets must be 4 finite D-H angles, got {joints_deg!r}")
    if not arm.within_limits(q):
        raise ValueError(f"joint targets {q} are outside the arm's limits {arm.limits_deg.tolist()}")
    if not math.isfinite(speed_deg_s) or speed_deg_s <= 0:
        raise ValueError(f"speed must be a positive number of deg/s, got {speed_deg_s!r}")
    return q
