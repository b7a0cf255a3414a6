"""Errors shared across palmpick. Library code raises these; the CLI turns them into messages."""


class PalmpickError(Exception):
    """Base of every error palmpick raises on purpose."""


class ConfigError(PalmpickError, ValueError):
    """A robot config value is missing or wrong. The message names the field."""

    def __init__(self, field: str, message: str):
        self.field = field
        super().__init__(f"{field}: {message}")


class DeviceNotFound(PalmpickError):
    """A real device (serial port, Leap service, LeapC bindings) is not there. Never a silent fallback."""
