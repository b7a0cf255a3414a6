"""Errors shared across palmpick. Library code raises these; the CLI turns them into messages.

The command line has one error path (palmpick.cli.main): a PalmpickError becomes one line on stderr and an
exit status, never a traceback. UsageError (exit 2) is a command line that is wrong by itself (a number out
of range, an output path that cannot be written); every other PalmpickError (exit 1) is an input that was
looked at and found missing or bad (a config, a recording, a device).
"""

EXIT_INPUT = 1  # an input was read (or looked for) and is bad
EXIT_USAGE = 2  # the command line itself is wrong (argparse's own status for its errors)


class PalmpickError(Exception):
    """Base of every error palmpick raises on purpose."""

    exit_status = EXIT_INPUT


class UsageError(PalmpickError):
    """The command line is wrong by itself: checked before any work starts. Exit status 2."""

    exit_status = EXIT_USAGE


class InputError(PalmpickError):
    """An input the command read is bad as a whole (a recording with no frames, a session with no events)."""


class ConfigError(PalmpickError, ValueError):
    """A robot config value is missing or wrong. The message names the field (and the file, once loaded)."""

    def __init__(self, field: str, message: str, source: str = ""):
        self.field = field
        self.message = message
        self.source = source
        super().__init__(f"{source}: {field}: {message}" if source else f"{field}: {message}")

    def in_file(self, source: str) -> "ConfigError":
        """The same error, its message starting with the file it came from."""
        err = ConfigError(self.field, self.message, source)
        err.__cause__ = self.__cause__
        return err


class DeviceNotFound(PalmpickError):
    """A real device (serial port, Leap service, LeapC bindings) is not there. Never a silent fallback."""
