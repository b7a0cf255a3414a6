"""The direct Dynamixel bus (Protocol 1.0): a codec without hardware, control tables as data, a
dynamixel-sdk backend behind the Robot protocol (motion only), and bring-up tools for a new arm."""

from palmpick.robots.dynamixel.robot import CannotPick, DynamixelRobot, open_bus

__all__ = ["CannotPick", "DynamixelRobot", "open_bus"]
