"""The [hand] section of a robot config: which hand steers and where the Leap service is."""

from __future__ import annotations

from dataclasses import dataclass
from urllib.parse import urlparse

from palmpick.errors import ConfigError
from palmpick.fields import reject_unknown

SIDES = ("right", "left")


@dataclass(frozen=True)
class HandConfig:
    # with two hands in view the right one steers unless configured otherwise (docs/architecture.md)
    steering_side: str = "right"
    leap_url: str = "ws://127.0.0.1:6437"  # the Leap service's WebSocket (leapjs's default host and port)
    reconnect_s: float = 1.0  # wait before reconnecting to a lost service (doubles up to 8x)

    def __post_init__(self) -> None:
        if self.steering_side not in SIDES:
            raise ConfigError("hand.steering_side", f"must be one of {SIDES}, got {self.steering_side!r}")
        url = urlparse(self.leap_url) if isinstance(self.leap_url, str) else None
        if url is None or url.scheme not in ("ws", "wss") or not url.hostname:
            raise ConfigError("hand.leap_url", f"must be ws://host:port, got {self.leap_url!r}")
        r = self.reconnect_s
        if isinstance(r, bool) or not isinstance(r, int | float) or not 0.01 <= r <= 60:
            raise ConfigError("hand.reconnect_s", f"must be 0.01..60 s, got {r!r}")

    @classmethod
    def from_dict(cls, raw: object, field_name: str = "hand") -> HandConfig:
        if raw is None:
            return cls()
        if not isinstance(raw, dict):
            raise ConfigError(field_name, "must be a table")
        reject_unknown(raw, set(cls.__dataclass_fields__), field_name)
        return cls(**raw)
