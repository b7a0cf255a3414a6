"""The lower computer (OpenCM 9.04 firmware, or its emulator on a pty) over serial, as a Robot."""

from palmpick.config import RobotConfig
from palmpick.robots.lower.robot import LowerRobot, open_lower


def LowerComputerRobot(cfg: RobotConfig, port: str) -> LowerRobot:  # noqa: N802 - the HMI's name for it
    """LowerRobot with the (config, port) argument order palmpick.hmi.live uses."""
    return LowerRobot(port, cfg)


__all__ = ["LowerComputerRobot", "LowerRobot", "open_lower"]
