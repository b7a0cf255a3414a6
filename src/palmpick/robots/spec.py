"""Robots by name: `sim`, `serial:PORT[@BAUD]` (the lower computer), `dynamixel:PORT[@BAUD]` (a U2D2 bus).

Every command that takes `--robot`, and the interface's Communication panel, opens a robot here, so a name
means the same thing everywhere (the command table of the README). Each command's `--robot` help lists
the kinds it accepts from ROBOT_KINDS (commands/_common.py's add_robot_option). A missing or untrustworthy device is DeviceNotFound naming
it: never a silent switch to another backend. The panel passes what the operator typed, so a port must be
a character device (a tty, a pty, /dev/serial/by-id/...): a regular file or a directory is refused before
anything opens it.
"""

from __future__ import annotations

import os
import re
import stat
from dataclasses import dataclass
from typing import TYPE_CHECKING

from palmpick.errors import DeviceNotFound, PalmpickError
from palmpick.robots.base import Robot

if TYPE_CHECKING:  # the config (numpy and the rest) is not imported to build a command's --help
    from palmpick.config import RobotConfig
    from palmpick.robots.sim.scene import Scene

# how each kind is written, and what it is: the one source of every --robot help and error
ROBOT_KINDS = {
    "sim": ("sim", "the MuJoCo arm and its simulated tree"),
    "serial": ("serial:PORT[@BAUD]", "the lower computer, the OpenCM 9.04 firmware"),
    "dynamixel": ("dynamixel:PORT[@BAUD]", "a U2D2 bus: motion only, it cannot pick"),
    "none": ("none", "no robot: connect one in the page's Communication panel"),
}
ROBOTS = tuple(ROBOT_KINDS[k][0] for k in ("sim", "serial", "dynamixel"))  # what open_robot opens


@dataclass(frozen=True)
class RobotSpec:
    kind: str  # "sim" | "serial" | "dynamixel"
    port: str | None = None
    baud: int | None = None  # None: the config's (bus) or the link's default

    def __str__(self) -> str:
        if self.kind == "sim":
            return "sim"
        return f"{self.kind}:{self.port}" + (f"@{self.baud}" if self.baud else "")


def parse_robot_spec(text: str, baud: int | None = None) -> RobotSpec:
    """`sim`, `serial:/dev/ttyACM0`, `dynamixel:/dev/ttyUSB0@57600`; a bare device path means the lower
    computer (what the paper's port field holds). `baud` applies when the text carries none."""
    s = str(text).strip()
    if not s:
        raise PalmpickError(f"no robot given (known: {', '.join(ROBOTS)})")
    if s == "sim":
        return RobotSpec("sim")
    if s.startswith("/") or re.fullmatch(r"COM\d+", s):  # a bare port: the lower computer's
        kind, rest = "serial", s
    else:
        kind, _, rest = s.partition(":")
    if kind not in ("serial", "dynamixel") or not rest:
        raise PalmpickError(f"unknown robot {text!r} (known: {', '.join(ROBOTS)})")
    port, _, b = rest.partition("@")
    if b:
        try:
            baud = int(b)
        except ValueError:
            raise PalmpickError(f"robot {text!r}: baud {b!r} is not a number") from None
    # the one table of rates a host link and a Dynamixel bus run at (config.py: the e-manuals' Protocol 1.0
    # list); imported here, not at the top: the config pulls in numpy and the arm, a spec parse needs neither
    from palmpick.config import PROTOCOL1_BAUDS

    if baud is not None and baud not in PROTOCOL1_BAUDS:
        raise PalmpickError(
            f"robot {text!r}: baud {baud} is not one of {', '.join(map(str, PROTOCOL1_BAUDS))}"
        )
    return RobotSpec(kind, port, baud)


def check_port(port: str) -> None:
    """The port must exist and be a character device: the panel never opens a file an operator typed."""
    try:
        st = os.stat(port)
    except FileNotFoundError:
        raise DeviceNotFound(f"no serial port {port} (is the board / U2D2 plugged in?)") from None
    except OSError as exc:
        raise DeviceNotFound(f"serial port {port}: {exc.strerror}") from None
    if not stat.S_ISCHR(st.st_mode):
        raise DeviceNotFound(f"{port} is not a serial port (not a character device)")


@dataclass
class OpenedRobot:
    robot: Robot
    spec: RobotSpec
    scene: Scene | None = None  # the simulator's tree and basket (robots/sim/scene.py); None on a real arm


def open_robot(spec: RobotSpec | str, cfg: RobotConfig, fruits: int = 6, seed: int = 1) -> OpenedRobot:
    """Open (not connect) the robot `spec` names; connect() is the caller's, so it can choose when."""
    spec = parse_robot_spec(spec) if isinstance(spec, str) else spec
    if spec.kind == "sim":
        from palmpick.control.clock import SimClock
        from palmpick.robots.sim.robot import SimRobot
        from palmpick.robots.sim.scene import make_scene

        scene = make_scene(cfg, fruits, seed)
        return OpenedRobot(SimRobot(cfg, scene, SimClock()), spec, scene)
    assert spec.port is not None
    check_port(spec.port)
    if spec.kind == "serial":
        from palmpick.robots.lower.robot import LowerRobot

        return OpenedRobot(LowerRobot(spec.port, cfg, link_baud=spec.baud or 1_000_000), spec)
    from palmpick.robots.dynamixel.robot import DynamixelRobot
    from palmpick.robots.dynamixel.sdk_bus import SdkBus

    return OpenedRobot(DynamixelRobot(SdkBus(spec.port, spec.baud or cfg.bus.baud), cfg), spec)
