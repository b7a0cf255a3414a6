"""palmpick: a Leap Motion palm steers a Dynamixel arm over a fruit tree; a double tap picks."""

__version__ = "0.1.0"
