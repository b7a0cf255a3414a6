"""The [remote] section of a robot config: the robot station's safety timings and what it publishes."""

from __future__ import annotations

from dataclasses import dataclass

from palmpick.errors import ConfigError
from palmpick.fields import boolean, integer, number, reject_unknown, table


@dataclass(frozen=True)
class RemoteConfig:
    # The arm holds within silence_timeout_ms + tick_ms of the operator's last fresh hand message: the
    # bound is 150 ms (docs/remote.md, "Safety on the robot's side"). The timeout must exceed the sensor's frame gap (Leap 50-120 Hz: <= 20 ms)
    # with room for jitter on a Wi-Fi link.
    silence_timeout_ms: float = 100.0
    tick_ms: float = 10.0
    lease_ttl_s: float = 2.0
    max_age_ms: float = 100.0  # older hand data is stale (freshness.py)
    synced_clocks: bool = False  # True: the two hosts' clocks agree (NTP/PTP, or one host)
    state_hz: float = 30.0  # joints/state publications per second
    camera_hz: float = 5.0  # 0: no camera
    camera_size: tuple[int, int] = (120, 160)  # height, width
    estop_retry_ms: float = 50.0  # the operator re-sends an unacknowledged e-stop this often

    def __post_init__(self) -> None:
        number(self.silence_timeout_ms, "remote.silence_timeout_ms", lo=20.0, hi=10_000.0)
        number(self.tick_ms, "remote.tick_ms", lo=1.0, hi=100.0)
        if self.tick_ms >= self.silence_timeout_ms:
            raise ConfigError(
                "remote.tick_ms", f"must be below silence_timeout_ms ({self.silence_timeout_ms})"
            )
        number(self.lease_ttl_s, "remote.lease_ttl_s", lo=0.2, hi=600.0)
        number(self.max_age_ms, "remote.max_age_ms", lo=1.0, hi=10_000.0)
        boolean(self.synced_clocks, "remote.synced_clocks")
        number(self.state_hz, "remote.state_hz", lo=1.0, hi=500.0)
        number(self.camera_hz, "remote.camera_hz", lo=0.0, hi=30.0)
        if not isinstance(self.camera_size, tuple | list) or len(self.camera_size) != 2:
            raise ConfigError("remote.camera_size", f"must be [height, width], got {self.camera_size!r}")
        for i, v in enumerate(self.camera_size):
            integer(v, f"remote.camera_size[{i}]", lo=16, hi=1080)
        number(self.estop_retry_ms, "remote.estop_retry_ms", lo=5.0, hi=1000.0)

    @classmethod
    def from_dict(cls, raw: object, field_name: str = "remote") -> RemoteConfig:
        raw = dict(table(raw, field_name))
        reject_unknown(raw, set(cls.__dataclass_fields__), field_name)
        if "camera_size" in raw and isinstance(raw["camera_size"], list):
            raw["camera_size"] = tuple(raw["camera_size"])
        return cls(**raw)

    @property
    def hold_bound_ms(self) -> float:
        return self.silence_timeout_ms + self.tick_ms
