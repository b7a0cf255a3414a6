"""Requests over a serial port (pyserial): one line out, its acknowledgement back, with timeouts, safe
retries and reconnects.

Retrying is safe because the board answers a retransmitted line (same seq, same letter) with its cached
reply and does not run it twice (docs/protocol.md, "At most once"). That holds while the board stays up; a
reconnect may mean the board rebooted and lost the cache, so a request that must not run twice ('d', 'b')
is not resent after a reconnect: the caller gets LinkLost and asks the board's status instead. The cache
holds one reply, the last line's ('s' excepted, which is never cached): once another line has gone out after
a 'd' or 'b', that line is not resent either (the board would take it for a new command).
"""

from __future__ import annotations

import logging
import os
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

from palmpick.errors import DeviceNotFound
from palmpick.link.codec import LINE_MAX, BadLine, LinkError, Refused, Reply, encode, parse_reply

if TYPE_CHECKING:  # pyserial is the hw extra, imported when a port opens
    from serial import Serial

log = logging.getLogger(__name__)


class LinkLost(LinkError):
    """A request that must not run twice cannot be resent: the device went away while it was in flight, or
    the board's one-line cache no longer holds its reply."""


_ONCE = (b"d", b"b")  # lines that must not run twice (a second pick, a second drop)

Direction = Literal["tx", "rx"]  # host -> lower computer, lower computer -> host


def _text(line: bytes) -> str:
    return line.decode("ascii", "replace").rstrip("\r\n")


@dataclass
class LinkStats:
    requests: int = 0
    retransmits: int = 0
    timeouts: int = 0
    bad_lines: int = 0  # received lines that failed CRC or syntax (discarded)
    stale_replies: int = 0  # replies to an earlier seq (a late ack after a retransmit)
    reconnects: int = 0
    boots_seen: int = 0


def _open_serial(port: str, baud: int):
    import serial  # pyserial: the [hw] extra

    if not os.path.exists(port):
        raise DeviceNotFound(f"serial port {port} does not exist (is the lower computer plugged in?)")
    try:
        return serial.Serial(port, baud, timeout=0, write_timeout=1.0, exclusive=True)
    except (serial.SerialException, OSError) as exc:
        raise DeviceNotFound(f"cannot open serial port {port}: {exc}") from exc


class SerialLink:
    def __init__(
        self,
        port: str,
        baud: int = 1_000_000,
        timeout_s: float = 0.05,
        retries: int = 3,
        reconnect_s: float = 3.0,
    ) -> None:
        if timeout_s <= 0 or retries < 0 or reconnect_s < 0:
            raise ValueError("timeout_s must be > 0, retries and reconnect_s >= 0")
        self.port, self.baud = port, baud
        self.timeout_s, self.retries, self.reconnect_s = timeout_s, retries, reconnect_s
        self.stats = LinkStats()
        self.events: deque[Reply] = deque(maxlen=64)  # 'D' and 'B' lines, in arrival order
        self._ser: Serial | None = None  # pyserial's port while open
        self._buf = bytearray()
        self._seq = int.from_bytes(os.urandom(2), "little") % 60000 + 1
        self.reconnected = False  # set on every reconnect; the owner clears it after re-sending params
        # the last line that may have replaced the board's cached reply (any letter but 's'; some refusals
        # are not cached, so this errs towards not resending), and the 'd' / 'b' lines sent
        self._last_cached: bytes | None = None
        self._once_sent: deque[bytes] = deque(maxlen=16)
        # called with every line put on the wire (the fault benchmark and tests compare it with what the
        # firmware executed)
        self.on_send: Callable[[bytes], None] | None = None
        # called with every whole line that went out ("tx", after the port took it) or came in ("rx"),
        # decoded and without its line end: the interface's sent/received areas (paper 2.8.3) and the session
        self.on_line: Callable[[Direction, str], None] | None = None

    # -- connection -------------------------------------------------------------------------------------
    def open(self) -> None:
        self._ser = _open_serial(self.port, self.baud)
        self._buf.clear()

    def close(self) -> None:
        if self._ser is not None:
            try:
                self._ser.close()
            except OSError:
                pass
        self._ser = None

    @property
    def is_open(self) -> bool:
        return self._ser is not None

    def _reconnect(self) -> None:
        """Reopens the same path until it is back (a USB re-plug) or reconnect_s has passed."""
        self.close()
        deadline = time.monotonic() + self.reconnect_s
        last: Exception | None = None
        while True:
            try:
                self.open()
                self.stats.reconnects += 1
                self.reconnected = True
                self._last_cached = None  # the board may have rebooted: its cache is gone
                log.warning("link: reconnected to %s", self.port)
                return
            except DeviceNotFound as exc:
                last = exc
            if time.monotonic() >= deadline:
                raise LinkError(
                    f"lost {self.port} and it did not come back within {self.reconnect_s} s: {last}"
                )
            time.sleep(0.05)

    # -- bytes ------------------------------------------------------------------------------------------
    def _write(self, data: bytes) -> None:
        import serial

        if self._ser is None:
            self._reconnect()
        if self.on_send is not None:
            self.on_send(data)
        if data[:1] != b"s":
            self._last_cached = data
        if data[:1] in _ONCE:
            self._once_sent.append(data)
        ser = self._ser
        if ser is None:
            raise _Gone("the port was closed")
        try:
            ser.write(data)
        except (serial.SerialException, OSError) as exc:
            raise _Gone(str(exc)) from exc
        if self.on_line is not None:
            self.on_line("tx", _text(data))

    def _readline(self, deadline: float) -> bytes | None:
        import serial

        while True:
            nl = self._buf.find(b"\n")
            if nl >= 0:
                line = bytes(self._buf[: nl + 1])
                del self._buf[: nl + 1]
                if self.on_line is not None:
                    self.on_line("rx", _text(line))
                return line
            if len(self._buf) > 4 * LINE_MAX:  # garbage without a newline: drop it
                self._buf.clear()
                self.stats.bad_lines += 1
            remaining = deadline - time.monotonic()
            ser = self._ser  # None once closed from another thread: the link is gone
            if ser is None:
                raise _Gone("the port was closed")
            try:
                if remaining <= 0:
                    # A last look before calling it a timeout: bytes that arrived while this process was
                    # held up (a loaded host) are an answer, not a loss.
                    waiting = ser.in_waiting
                    if not waiting:
                        return None
                    self._buf.extend(ser.read(waiting))
                    if b"\n" not in self._buf:
                        return None
                    continue
                ser.timeout = remaining
                chunk = ser.read(max(1, ser.in_waiting))
            except (serial.SerialException, OSError, TypeError, AttributeError) as exc:
                raise _Gone(str(exc)) from exc
            self._buf.extend(chunk)

    def read_events(self, wait_s: float = 0.0) -> list[Reply]:
        """Reads whatever lines are waiting (harvest reports, boots) without sending anything."""
        deadline = time.monotonic() + wait_s
        try:
            while True:
                raw = self._readline(deadline)
                if raw is None:
                    break
                self._take_unsolicited(raw)
        except _Gone:
            self._reconnect()
        out = list(self.events)
        self.events.clear()
        return out

    def _take_unsolicited(self, raw: bytes) -> Reply | None:
        try:
            reply = parse_reply(raw)
        except BadLine as exc:
            self.stats.bad_lines += 1
            log.debug("link: discarded %s", exc)
            return None
        if reply.kind in ("D", "B"):
            if reply.kind == "B":
                self.stats.boots_seen += 1
            self.events.append(reply)
            return None
        return reply

    # -- pipelining (benchmarks: several lines in flight) ----------------------------------------------
    def send_line(self, line: bytes) -> None:
        try:
            self._write(line)
        except _Gone as exc:
            raise LinkError(f"{self.port} went away: {exc}") from exc

    def read_reply(self, deadline: float) -> Reply | None:
        """The next acknowledgement or refusal before the deadline (harvest and boot lines go to events)."""
        try:
            while True:
                raw = self._readline(deadline)
                if raw is None:
                    return None
                reply = self._take_unsolicited(raw)
                if reply is not None:
                    return reply
        except _Gone as exc:
            raise LinkError(f"{self.port} went away: {exc}") from exc

    # -- requests ---------------------------------------------------------------------------------------
    def skip_to(self, seq: int) -> None:
        """The next request uses seq + 1 (after lines numbered by the caller, e.g. the parameter lines)."""
        self._seq = seq

    def next_seq(self) -> int:
        self._seq = self._seq % 65535 + 1  # 1..65535: seq 0 is the board's "unknown"
        return self._seq

    def request(
        self,
        letter: str,
        args: tuple[int, ...] = (),
        pairs: dict[str, int] | None = None,
        *,
        resend_after_reconnect: bool = True,
        timeout_s: float | None = None,
        retries: int | None = None,
    ) -> Reply:
        """Sends one command and returns its 'A' reply; Refused for 'N'; LinkError when nothing comes."""
        seq = self.next_seq()
        line = encode(letter, seq, args, pairs)
        return self.request_line(
            seq, line, resend_after_reconnect=resend_after_reconnect, timeout_s=timeout_s, retries=retries
        )

    def request_line(
        self,
        seq: int,
        line: bytes,
        *,
        resend_after_reconnect: bool = True,
        timeout_s: float | None = None,
        retries: int | None = None,
    ) -> Reply:
        timeout = self.timeout_s if timeout_s is None else timeout_s
        tries = 1 + (self.retries if retries is None else retries)
        self.stats.requests += 1
        for attempt in range(tries):
            if line[:1] in _ONCE and line in self._once_sent and self._last_cached != line:
                raise LinkLost(
                    f"{line[:1].decode()!r} {seq} was sent before and another line since: the board no longer "
                    "holds its reply and would run it again; not resent: ask the board's status"
                )
            if attempt:
                self.stats.retransmits += 1
            try:
                self._write(line)
                deadline = time.monotonic() + timeout
                while True:
                    raw = self._readline(deadline)
                    if raw is None:
                        self.stats.timeouts += 1
                        break  # retransmit
                    reply = self._take_unsolicited(raw)
                    if reply is None:
                        continue
                    if reply.kind == "N" and reply.seq == 0:
                        break  # the board got a corrupted line (ours): retransmit now, not after the timeout
                    if reply.seq != seq:
                        self.stats.stale_replies += 1
                        continue
                    if reply.kind == "N":
                        raise Refused(seq, reply.code or "?", reply.detail)
                    return reply
            except _Gone as exc:
                log.warning("link: %s went away: %s", self.port, exc)
                self._reconnect()
                if not resend_after_reconnect:
                    raise LinkLost(
                        f"{self.port} went away while {line[:1].decode()!r} {seq} was in flight; "
                        "not resent (it must not run twice): ask the board's status"
                    ) from exc
        raise LinkError(f"no answer from {self.port} to {line[:1].decode()!r} {seq} after {tries} tries")


class _Gone(Exception):
    """The serial device disappeared (read/write failed)."""
