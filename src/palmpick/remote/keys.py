"""Key expressions: every key palmpick's remote layer uses, built here and nowhere else.

Everything of one robot lives under `palmpick/robot/<robot>/`. What an operator sends lives under
`.../op/<operator>/`, where <operator> is the operator's certificate common name: the robot's access
control lets each operator write only below its own name, so the name in the key is what Zenoh
authenticated, not what the sender claims.
"""

from __future__ import annotations

import re

ROOT = "palmpick/robot"
# A chunk of a Zenoh key may not hold '/', '*', '$', '?', '#'; we allow a conservative set that is also
# a valid certificate common name and file name.
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.\-]{0,62}$")

# robot -> everyone allowed to watch: the loop's EventBus topics (control/events.py) under state/
STATE_TOPICS = (
    "hand/filtered",
    "target",
    "joints/command",
    "joints/state",
    "tap",
    "pick",
    "mode",
    "safety",
    "stop",
    "lease",
    "station",
)
# operator -> robot, below op/<operator>/
OPERATOR_PUTS = ("hand", "event", "estop")
OPERATOR_QUERIES = ("lease", "control", "estop")


def check_name(name: str, what: str = "name") -> str:
    if not isinstance(name, str) or not _NAME.match(name):
        raise ValueError(
            f"{what} {name!r} must be 1-63 characters of letters, digits, '_', '.', '-' (a key chunk)"
        )
    return name


def robot_root(robot: str) -> str:
    return f"{ROOT}/{check_name(robot, 'robot id')}"


def alive(robot: str) -> str:
    """Liveliness token of a running robot station (operators discover robots with it)."""
    return f"{robot_root(robot)}/alive"


def all_alive() -> str:
    return f"{ROOT}/*/alive"


def state(robot: str, topic: str) -> str:
    if topic not in STATE_TOPICS:
        raise ValueError(f"unknown state topic {topic!r} (known: {', '.join(STATE_TOPICS)})")
    return f"{robot_root(robot)}/state/{topic}"


def all_state(robot: str) -> str:
    return f"{robot_root(robot)}/state/**"


def camera(robot: str) -> str:
    return f"{robot_root(robot)}/camera"


def operator_root(robot: str, operator: str) -> str:
    return f"{robot_root(robot)}/op/{check_name(operator, 'operator id')}"


def operator_key(robot: str, operator: str, what: str) -> str:
    if what not in OPERATOR_PUTS + OPERATOR_QUERIES + ("alive",):
        raise ValueError(f"unknown operator key {what!r}")
    return f"{operator_root(robot, operator)}/{what}"


def all_operators(robot: str, what: str) -> str:
    """`palmpick/robot/<robot>/op/*/<what>`: the robot station listens to every operator at once."""
    return f"{robot_root(robot)}/op/*/{what}"


def parse_operator_key(robot: str, key: str) -> tuple[str, str]:
    """(operator, what) of a key below op/; ValueError for any other key."""
    prefix = f"{robot_root(robot)}/op/"
    if not key.startswith(prefix):
        raise ValueError(f"{key!r} is not an operator key of robot {robot!r}")
    rest = key[len(prefix) :].split("/")
    if len(rest) != 2:
        raise ValueError(f"{key!r} is not <operator>/<what>")
    return check_name(rest[0], "operator id"), rest[1]


def parse_robot(key: str) -> str:
    """The robot id of any key below palmpick/robot/."""
    parts = key.split("/")
    if len(parts) < 3 or "/".join(parts[:2]) != ROOT:
        raise ValueError(f"{key!r} is not a palmpick robot key")
    return check_name(parts[2], "robot id")
