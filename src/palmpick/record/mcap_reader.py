"""Read a palmpick session back from MCAP, whole or cut short by a crash.

The reader walks the file record by record (mcap's StreamReader), so it needs neither the summary nor
the footer that a killed recorder never wrote: it returns every event of every complete chunk and says
whether the file ended early.
"""

from __future__ import annotations

import json
import logging
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, Footer, Message, Metadata
from mcap.stream_reader import StreamReader

from palmpick.errors import PalmpickError
from palmpick.record.mcap_writer import CONFIG_TOPIC, PROFILE, SESSION_METADATA

log = logging.getLogger(__name__)

MCAP_MAGIC = b"\x89MCAP0\r\n"


class SessionFileError(PalmpickError):
    """The file is not an MCAP session palmpick can read (the message says why)."""


@dataclass(frozen=True)
class Event:
    topic: str
    timestamp_us: int  # device microseconds (the event's decision time, docs/architecture.md)
    log_time_ns: int  # host wall clock when recorded
    payload: dict[str, Any]


@dataclass
class Session:
    path: Path
    events: list[Event] = field(default_factory=list)
    metadata: dict[str, str] = field(default_factory=dict)
    complete: bool = False  # False: the recorder did not close the file (crash, kill, power loss)
    profile: str = ""
    skipped: int = 0  # messages whose data was not valid JSON

    def topic(self, name: str) -> list[Event]:
        return [e for e in self.events if e.topic == name]

    @property
    def config_hash(self) -> str | None:
        return self.metadata.get("robot_hash")

    @property
    def config_raw(self) -> dict[str, Any] | None:
        text = self.metadata.get("robot_config_json")
        return json.loads(text) if text else None


def is_mcap(path: str | Path) -> bool:
    try:
        with open(path, "rb") as fh:
            return fh.read(len(MCAP_MAGIC)) == MCAP_MAGIC
    except OSError:
        return False


def read_session(path: str | Path) -> Session:
    """Every event of a session file, in recording order; tolerates a file cut short."""
    p = Path(path)
    if not p.is_file():
        raise SessionFileError(f"no such file: {p}")
    if not is_mcap(p):
        raise SessionFileError(f"{p}: not an MCAP file (no MCAP magic)")
    session = Session(path=p)
    channels: dict[int, str] = {}
    footer = False
    with open(p, "rb") as fh:
        records = StreamReader(fh, skip_magic=False).records
        try:
            for record in records:
                if isinstance(record, Channel):
                    channels[record.id] = record.topic
                elif isinstance(record, Message):
                    topic = channels.get(record.channel_id)
                    if topic is None:
                        session.skipped += 1
                        continue
                    try:
                        payload = json.loads(record.data)
                    except ValueError:
                        session.skipped += 1
                        continue
                    if topic == CONFIG_TOPIC:
                        continue
                    session.events.append(Event(topic, record.publish_time // 1000, record.log_time, payload))
                elif isinstance(record, Metadata) and record.name == SESSION_METADATA:
                    session.metadata = dict(record.metadata)
                elif isinstance(record, Footer):
                    footer = True
                elif isinstance(record, Chunk):  # only with emit_chunks; kept for clarity
                    continue
                elif hasattr(record, "profile"):
                    session.profile = record.profile
        except (McapError, struct.error, EOFError, ValueError) as exc:
            # A chunk cut in half by a crash: everything before it stays valid.
            log.warning("%s ends early (%s): read %d events", p, exc, len(session.events))
        else:
            session.complete = footer  # the footer and the closing magic after it were read
    if session.profile and session.profile != PROFILE:
        log.warning(
            "%s: MCAP profile %r, not palmpick's; reading its JSON channels anyway", p, session.profile
        )
    return session


def iter_leap_messages(path: str | Path):
    """A session as the Leap JSON messages of its hand frames (for palmpick.hand.sources.formats)."""
    from palmpick.record.leap_json import leap_messages_from_session

    yield from leap_messages_from_session(read_session(path).events)
