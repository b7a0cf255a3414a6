"""The loop's event payloads as frozen dataclasses, and their one JSON form.

The loop publishes each stage of a session on the EventBus (control/events.py). For the topics the
interface and the recorder read (the arm's command, state and acknowledgements, the target, the pick, the
mode, holds and refusals, the latched stop, the connection) the payload is one of the classes below, built
once where the event happens, so a reader uses typed fields and never re-checks a dict. The other topics
(the hand's, the taps', the serial lines') carry JSON dicts as they are made.

JSON is made only at the boundaries, by `to_json`: the MCAP recording (record/mcap_writer.py), Zenoh
(remote/robot_station.py) and a snapshot sent away. Its form is the recording format of docs/sessions.md,
key for key, so recordings made before these classes existed read the same (record/ reads them as JSON).
A field marked `_omitted_when_none` is left out when None, as the dicts left the key out; a field marked
`_spread` contributes its keys to the object itself (the details of a hold).

JSON coming in from another process (a remote robot's `state` messages, docs/remote.md) is not trusted:
`from_json` checks it and gives the class, or raises PayloadError naming what is wrong.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, ClassVar, Literal, TypeAlias, TypeGuard, TypeVar

from palmpick.control.assist_modes import ASSIST_MODES, ASSIST_PHASES, AssistMode, AssistPhase

Joints4: TypeAlias = tuple[float, float, float, float]  # theta1..theta4, D-H deg (eq. 1)
Vec3: TypeAlias = tuple[float, float, float]
# a JSON value (what json.dumps takes and json.loads gives): any of its shapes
Json: TypeAlias = Any
ConnectionKind = Literal["connected", "disconnected", "lost"]
CONNECTION_KINDS: tuple[ConnectionKind, ...] = ("connected", "disconnected", "lost")

T = TypeVar("T")
_OMIT = {"omit_none": True}
_SPREAD = {"spread": True}


def _omitted_when_none() -> Any:  # dataclasses.field's own return type: the field's value
    return field(default=None, metadata=_OMIT)


def _spread() -> Any:  # (as above)
    return field(default_factory=dict, metadata=_SPREAD)


class PayloadError(ValueError):
    """A payload from outside the process that is not what its topic carries."""


@dataclass(frozen=True)
class Event:
    """The base of the typed payloads; `topic` names the bus topic each is published on."""

    topic: ClassVar[str]


@dataclass(frozen=True)
class JointsCommand(Event):
    """`joints/command`: what the safety gate sent the robot (control/safety.py's Command)."""

    topic: ClassVar[str] = "joints/command"
    joints_deg: Joints4
    speed_deg_s: float
    held: bool
    reason: str | None  # why the gate held or changed the target (None: it followed the hand)


@dataclass(frozen=True)
class JointsState(Event):
    """`joints/state`: the measured joints and the pick phase (robots/base.py's RobotState), as the loop
    publishes them while a pick runs."""

    topic: ClassVar[str] = "joints/state"
    joints_deg: Joints4
    pick_phase: str


@dataclass(frozen=True)
class StateReport(JointsState):
    """`joints/state` as a live session's runner publishes it at `state_hz`: also the picks done, whether
    the gripper holds a fruit (None: the robot cannot tell) and the knife."""

    picks_done: int
    fruit_held: bool | None
    knife_on: bool


@dataclass(frozen=True)
class JointsAck(Event):
    """`joints/ack`: one command's acknowledgement (Table 4's manipulator response)."""

    topic: ClassVar[str] = "joints/ack"
    seq: int
    response_ms: float
    joints_deg: Joints4  # measured when acknowledged
    error_bits: tuple[int, ...]


@dataclass(frozen=True)
class Target(Event):
    """`target`: frame {4}'s origin in frame {0} (m) the hand points at, the box faces it was clamped to
    (x, y, z), and whether the IK found joints for it (else `reason`, an IK rejection of arm/selection.py)."""

    topic: ClassVar[str] = "target"
    target_m: Vec3
    clamped: tuple[bool, bool, bool]
    reachable: bool
    reason: str | None


@dataclass(frozen=True)
class PickTriggered(Event):
    """`pick`, at the trigger: the trigger's event (signal/trigger.py's Pick.as_event, or the operator's
    button) and whether the safety gate let the sequence start (else `reason`)."""

    topic: ClassVar[str] = "pick"
    trigger: dict[str, Any]  # the trigger's own JSON event, as replay prints it
    accepted: bool
    reason: str | None = _omitted_when_none()


@dataclass(frozen=True)
class PickFinished(Event):
    """`pick`, at the end of the sequence: the robot's last phase ("done", "aborted") and whether it held
    the fruit during the pick; `fruit`: which one, for a robot that can tell (none of today's can)."""

    topic: ClassVar[str] = "pick"
    result: str
    fruit_held: bool | None
    fruit: str | None = _omitted_when_none()


@dataclass(frozen=True)
class ModeChange(Event):
    """`mode`: the loop's mode (control/modes.py) and the collaborative switch (Fig. 11); `tracking`
    is set once the arm reached the ready pose and follows the hand."""

    topic: ClassVar[str] = "mode"
    mode: str
    # (declared here, given by keyword: the JSON keeps the loop's key order, mode, tracking, collaborative)
    tracking: bool | None = field(default=None, kw_only=True, metadata=_OMIT)
    collaborative: bool


@dataclass(frozen=True)
class RobotModeChange(ModeChange):
    """`mode` when the loop starts on a robot or changes robot: the robot's name (None: no robot)."""

    robot: str | None = None


@dataclass(frozen=True)
class SettingChanged(Event):
    """`mode`, for a setting of the settings window the operator changed (control/loop.py's SETTINGS)."""

    topic: ClassVar[str] = "mode"
    setting: str
    value: object  # the value as the operator gave it (a number, a side, a keep-out box as JSON)


@dataclass(frozen=True)
class Hold(Event):
    """`safety`: the arm holds, and why (the gate's reason, a lost robot, a remote station's watchdog);
    `detail`: numbers the station adds (how long the operator was silent, ...), spread into the JSON."""

    topic: ClassVar[str] = "safety"
    hold: str | None
    detail: dict[str, Any] = _spread()


@dataclass(frozen=True)
class PickRefused(Event):
    """`safety`: a pick the gate refused, and why."""

    topic: ClassVar[str] = "safety"
    refused: Literal["pick"] = field(default="pick", init=False)
    reason: str


@dataclass(frozen=True)
class StopSet(Event):
    """`stop`: the stop latched, with its cause (docs/protocol.md, "The stop latches")."""

    topic: ClassVar[str] = "stop"
    latched: bool = field(default=True, init=False)
    cause: str


@dataclass(frozen=True)
class StopReset(Event):
    """`stop`: the operator's Reset cleared the latched stop (`cleared`: its cause; `by`: who)."""

    topic: ClassVar[str] = "stop"
    latched: bool = field(default=False, init=False)
    cleared: str | None
    by: str


@dataclass(frozen=True)
class Connection(Event):
    """`connection`: the robot the session drives was connected, disconnected or lost (`robot`: its
    spec, `name`: what it calls itself, `detail`: why, when lost)."""

    topic: ClassVar[str] = "connection"
    event: ConnectionKind
    robot: str
    name: str
    detail: str | None = _omitted_when_none()


@dataclass(frozen=True)
class AssistState(Event):
    """`assist`: what the picking assist makes of the operator's motion, published when it changes.
    `mode` off / snap / auto and `level` 0-1 (the operator's setting); `phase`: idle (no fruit meant),
    intent (a fruit is highlighted: `fruit` the perception tracker's id, `fruit_m` its centre in frame {0},
    m, `confidence` 0-1 of the intent), confirmed (auto: the double tap confirmed it, the arm finishes the
    approach), cancelled (the hand moved away, or the operator's stop: `reason`)."""

    topic: ClassVar[str] = "assist"
    mode: AssistMode
    level: float
    phase: AssistPhase
    fruit: int | None = None
    fruit_m: Vec3 | None = None
    confidence: float = 0.0
    reason: str | None = _omitted_when_none()


Payload: TypeAlias = Event | dict[str, Any]  # a typed event, or a topic that carries JSON as it is made


def _plain(value: object) -> Json:
    if isinstance(value, Enum):
        return value.value
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def to_json(payload: Payload) -> dict[str, Any]:
    """The payload's JSON object (the recording format); a dict payload is already one."""
    if isinstance(payload, dict):
        return payload
    out: dict[str, Any] = {}
    for f in dataclasses.fields(payload):
        value = getattr(payload, f.name)
        if f.metadata.get("spread"):
            out |= _plain(value)
        elif value is not None or not f.metadata.get("omit_none"):
            out[f.name] = _plain(value)
    return out


# ---- JSON from another process, checked --------------------------------------------------------------
def _is_number(x: object) -> TypeGuard[int | float]:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def _numbers(d: dict[str, Any], key: str, n: int) -> tuple[float, ...]:
    v = d.get(key)
    if not isinstance(v, list | tuple) or len(v) != n or not all(_is_number(x) for x in v):
        raise PayloadError(f"{key} must be {n} finite numbers, got {v!r}")
    return tuple(float(x) for x in v)


def _typed(d: dict[str, Any], key: str, kind: type[T]) -> T:
    v = d.get(key)
    if not isinstance(v, kind) or (kind is int and isinstance(v, bool)):
        raise PayloadError(f"{key} must be {kind.__name__}, got {v!r}")
    return v


def _optional(d: dict[str, Any], key: str, kind: type[T]) -> T | None:
    if d.get(key) is None:
        return None
    try:
        return _typed(d, key, kind)
    except PayloadError as exc:
        raise PayloadError(f"{exc} (or null)") from None


def _joints(d: dict[str, Any]) -> Joints4:
    q = _numbers(d, "joints_deg", 4)
    return (q[0], q[1], q[2], q[3])


def _state(d: dict[str, Any]) -> JointsState:
    q, phase = _joints(d), _typed(d, "pick_phase", str)
    if "picks_done" not in d:
        return JointsState(q, phase)
    return StateReport(
        q,
        phase,
        _typed(d, "picks_done", int),
        _optional(d, "fruit_held", bool),
        _typed(d, "knife_on", bool),
    )


def _command(d: dict[str, Any]) -> JointsCommand:
    speed = d.get("speed_deg_s")
    if not _is_number(speed):
        raise PayloadError(f"speed_deg_s must be a finite number, got {speed!r}")
    return JointsCommand(_joints(d), float(speed), _typed(d, "held", bool), _optional(d, "reason", str))


def _target(d: dict[str, Any]) -> Target:
    t = _numbers(d, "target_m", 3)
    clamped = d.get("clamped")
    if (
        not isinstance(clamped, list | tuple)
        or len(clamped) != 3
        or not all(isinstance(c, bool) for c in clamped)
    ):
        raise PayloadError(f"clamped must be 3 booleans, got {clamped!r}")
    return Target(
        (t[0], t[1], t[2]),
        (clamped[0], clamped[1], clamped[2]),
        _typed(d, "reachable", bool),
        _optional(d, "reason", str),
    )


def _pick(d: dict[str, Any]) -> PickTriggered | PickFinished:
    if "trigger" in d:
        return PickTriggered(
            _typed(d, "trigger", dict), _typed(d, "accepted", bool), _optional(d, "reason", str)
        )
    return PickFinished(
        _typed(d, "result", str),
        _optional(d, "fruit_held", bool),
        _optional(d, "fruit", str),
    )


def _mode(d: dict[str, Any]) -> ModeChange | SettingChanged:
    if "setting" in d:
        return SettingChanged(_typed(d, "setting", str), d.get("value"))
    mode, collab = _typed(d, "mode", str), _typed(d, "collaborative", bool)
    tracking = _optional(d, "tracking", bool)
    if "robot" in d:
        return RobotModeChange(mode, collab, tracking=tracking, robot=_optional(d, "robot", str))
    return ModeChange(mode, collab, tracking=tracking)


def _safety(d: dict[str, Any]) -> Hold | PickRefused:
    if "refused" in d:
        if d["refused"] != "pick":
            raise PayloadError(f"refused must be 'pick', got {d['refused']!r}")
        return PickRefused(_typed(d, "reason", str))
    detail = {k: v for k, v in d.items() if k != "hold"}
    return Hold(_optional(d, "hold", str), detail)


def _stop(d: dict[str, Any]) -> StopSet | StopReset:
    if _typed(d, "latched", bool):
        return StopSet(_typed(d, "cause", str))
    return StopReset(_optional(d, "cleared", str), _typed(d, "by", str))


def _connection(d: dict[str, Any]) -> Connection:
    kind = d.get("event")
    if kind not in CONNECTION_KINDS:
        raise PayloadError(f"event must be one of {CONNECTION_KINDS}, got {kind!r}")
    return Connection(kind, _typed(d, "robot", str), _typed(d, "name", str), _optional(d, "detail", str))


def _ack(d: dict[str, Any]) -> JointsAck:
    ms = d.get("response_ms")
    if not _is_number(ms):
        raise PayloadError(f"response_ms must be a finite number, got {ms!r}")
    bits = d.get("error_bits")
    if not isinstance(bits, list | tuple) or not all(
        isinstance(b, int) and not isinstance(b, bool) for b in bits
    ):
        raise PayloadError(f"error_bits must be integers, got {bits!r}")
    return JointsAck(_typed(d, "seq", int), float(ms), _joints(d), tuple(bits))


def _assist(d: dict[str, Any]) -> AssistState:
    mode, phase = d.get("mode"), d.get("phase")
    if mode not in ASSIST_MODES:
        raise PayloadError(f"mode must be one of {ASSIST_MODES}, got {mode!r}")
    if phase not in ASSIST_PHASES:
        raise PayloadError(f"phase must be one of {ASSIST_PHASES}, got {phase!r}")
    level, conf = d.get("level"), d.get("confidence", 0.0)
    if not _is_number(level) or not 0.0 <= level <= 1.0:
        raise PayloadError(f"level must be a number in 0-1, got {level!r}")
    if not _is_number(conf) or not 0.0 <= conf <= 1.0:
        raise PayloadError(f"confidence must be a number in 0-1, got {conf!r}")
    at = None if d.get("fruit_m") is None else _numbers(d, "fruit_m", 3)
    return AssistState(
        mode,
        float(level),
        phase,
        _optional(d, "fruit", int),
        None if at is None else (at[0], at[1], at[2]),
        float(conf),
        _optional(d, "reason", str),
    )


_READERS = {
    "joints/command": _command,
    "joints/state": _state,
    "joints/ack": _ack,
    "target": _target,
    "pick": _pick,
    "mode": _mode,
    "safety": _safety,
    "stop": _stop,
    "connection": _connection,
    "assist": _assist,
}
TYPED_TOPICS = frozenset(_READERS)


def from_json(topic: str, payload: object) -> Payload:
    """A payload another process sent for `topic`, checked: the typed event for a typed topic (PayloadError
    when it is not what the topic carries), the dict itself for the others."""
    if not isinstance(payload, dict):
        raise PayloadError(f"a {topic} payload must be a JSON object, got {type(payload).__name__}")
    read = _READERS.get(topic)
    return payload if read is None else read(payload)
