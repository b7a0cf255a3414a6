"""The session recorder: an EventBus listener that writes every loop event to an MCAP file.

Each topic of control/events.py becomes an MCAP channel (JSON messages, JSON Schema), so a session opens
in Foxglove as is. The robot config and its hash go in a metadata record at the start of the file.

Crash safety: MCAP compresses and indexes per chunk, and a chunk reaches the file only when it is
finished. A background thread finishes the open chunk every `flush_period_s` (default 0.5 s), and
`chunk_size` bounds a chunk in bytes, so a process killed at any instant loses at most the events of
the last flush period (< 1 s). A file cut short this way has no summary; record.mcap_reader reads it
record by record up to the cut.

Time: an MCAP message's publish_time is the event's device timestamp (Leap microseconds x 1000, never
rebased: docs/architecture.md, "Units and times"); log_time is the host's wall clock when recorded, which
keeps Foxglove's timeline monotonic even when a source restarts its clock.
"""

from __future__ import annotations

import json
import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType, Writer

from palmpick import __version__
from palmpick.config import RobotConfig
from palmpick.control.events import EventBus
from palmpick.control.payloads import Event, Json, Payload, to_json
from palmpick.errors import ConfigError
from palmpick.hand.frame import HandFrame
from palmpick.record.schemas import schema_for

log = logging.getLogger(__name__)

PROFILE = "palmpick"
SESSION_METADATA = "palmpick/session"
CONFIG_TOPIC = "session/config"


@dataclass(frozen=True)
class RecordSettings:
    flush_period_s: float = (
        0.5  # at most this much is lost on a crash (docs/sessions.md, Crash safety: at most 1 s)
    )
    chunk_size: int = 256 * 1024  # bytes of uncompressed messages before a chunk is finished anyway
    fsync: bool = False  # also survive power loss, at the cost of one fsync per flush

    def __post_init__(self) -> None:
        if not (isinstance(self.flush_period_s, int | float) and 0.01 <= self.flush_period_s <= 1.0):
            raise ConfigError(
                "record.flush_period_s", f"must be in [0.01, 1.0] s, got {self.flush_period_s!r}"
            )
        if (
            isinstance(self.chunk_size, bool)
            or not isinstance(self.chunk_size, int)
            or self.chunk_size < 1024
        ):
            raise ConfigError("record.chunk_size", f"must be an int >= 1024 bytes, got {self.chunk_size!r}")


def _jsonable(value: object) -> Json:
    # JSON has no NaN: a non-finite float is recorded as null (as the CLI prints it).
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return _jsonable(value.tolist())
    return value


class SessionRecorder:
    """Listener(topic, timestamp_us, payload) -> MCAP. Thread-safe; close() finishes the file."""

    def __init__(
        self,
        path: str | Path,
        config: RobotConfig | None = None,
        settings: RecordSettings | None = None,
        *,
        extra_metadata: dict[str, str] | None = None,
        wall_clock_ns: Callable[[], int] = time.time_ns,
    ) -> None:
        self.path = Path(path)
        self.settings = settings or RecordSettings()
        self._clock = wall_clock_ns
        self._lock = threading.Lock()
        self._stream = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(
            self._stream, chunk_size=self.settings.chunk_size, compression=CompressionType.ZSTD
        )
        self._writer.start(profile=PROFILE, library=f"palmpick {__version__}")
        self._channels: dict[str, int] = {}
        self._sequence: dict[str, int] = {}
        self._dirty = False
        self._closed = False
        self.messages = 0
        self.dropped = 0
        meta = {"palmpick_version": __version__, "started_unix_ns": str(self._clock())}
        if config is not None:
            meta |= {
                "robot_name": config.name,
                "robot_hash": config.hash,
                "robot_source": config.source,
                "robot_config_json": json.dumps(config.raw, sort_keys=True),
            }
        meta |= extra_metadata or {}
        self._writer.add_metadata(SESSION_METADATA, meta)
        if config is not None:
            # Also as a message, so Foxglove's panels (which show channels, not metadata) can see it.
            self._write(CONFIG_TOPIC, 0, {"name": config.name, "hash": config.hash, "config": config.raw})
        self._writer.flush()
        self._stop = threading.Event()
        self._flusher = threading.Thread(target=self._flush_periodically, name="mcap-flush", daemon=True)
        self._flusher.start()

    # -- the listener -------------------------------------------------------------------------------
    def __call__(self, topic: str, timestamp_us: int, payload: Payload) -> None:
        if isinstance(timestamp_us, bool) or not isinstance(timestamp_us, int) or timestamp_us < 0:
            self.dropped += 1
            log.warning(
                "not recorded: %s event with timestamp %r (want device microseconds >= 0)",
                topic,
                timestamp_us,
            )
            return
        if not isinstance(payload, dict | Event):
            self.dropped += 1
            log.warning(
                "not recorded: %s event whose payload is %s, not an event or a dict",
                topic,
                type(payload).__name__,
            )
            return
        with self._lock:
            if self._closed:
                return
            self._write(topic, timestamp_us, to_json(payload))

    def attach(self, bus: EventBus) -> Callable[[], None]:
        """Subscribe to a loop's bus; returns the unsubscribe function."""
        return bus.subscribe(self)

    def record_frame(self, frame: HandFrame) -> None:
        """One raw hand frame, as the Leap v6 JSON it came as ("hand/frame"; `palmpick replay` reads it)."""
        from palmpick.record.leap_json import FRAME_TOPIC, frame_to_leap_json

        self(FRAME_TOPIC, frame.timestamp_us, frame_to_leap_json(frame))

    def _write(self, topic: str, timestamp_us: int, payload: dict[str, Any]) -> None:
        try:  # the common case first: plain JSON, no NaN; only a payload that is not gets cleaned
            data = json.dumps(payload, allow_nan=False, separators=(",", ":")).encode()
        except (TypeError, ValueError):
            try:
                data = json.dumps(_jsonable(payload), allow_nan=False, separators=(",", ":")).encode()
            except (TypeError, ValueError) as exc:
                self.dropped += 1
                log.warning("not recorded: %s payload is not JSON-able: %s", topic, exc)
                return
        channel = self._channels.get(topic)
        if channel is None:
            schema = self._writer.register_schema(f"palmpick/{topic}", "jsonschema", schema_for(topic))
            channel = self._writer.register_channel(topic, "json", schema)
            self._channels[topic] = channel
            self._sequence[topic] = 0
        self._sequence[topic] += 1
        self._writer.add_message(
            channel,
            log_time=self._clock(),
            data=data,
            publish_time=timestamp_us * 1000,
            sequence=self._sequence[topic],
        )
        self.messages += 1
        self._dirty = True

    # -- crash safety ---------------------------------------------------------------------------------
    def _flush_periodically(self) -> None:
        while not self._stop.wait(self.settings.flush_period_s):
            self.flush()

    def flush(self) -> None:
        """Finish the open chunk and hand it to the OS (fsync too if configured)."""
        with self._lock:
            if self._closed or not self._dirty:
                return
            self._writer.flush()
            if self.settings.fsync:
                import os

                os.fsync(self._stream.fileno())
            self._dirty = False

    def close(self) -> None:
        """Write the summary (indexes, statistics) and close. Safe to call twice."""
        self._stop.set()
        if self._flusher.is_alive() and threading.current_thread() is not self._flusher:
            self._flusher.join(timeout=2.0)
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self._writer.finish()
            self._stream.close()
        log.info("session recorded to %s: %d messages, %d dropped", self.path, self.messages, self.dropped)

    def __enter__(self) -> SessionRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
