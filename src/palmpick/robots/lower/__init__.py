"""The lower computer (OpenCM 9.04 firmware, or its emulator on a pty) over serial, as a Robot."""

from palmpick.robots.lower.robot import LowerRobot, open_lower

__all__ = ["LowerRobot", "open_lower"]
