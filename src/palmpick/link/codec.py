"""Lines of the host <-> lower-computer protocol (docs/protocol.md).

    <letter> <seq> [args...]*<CRC-16/CCITT-FALSE of the bytes before '*', 4 hex digits>\\n

At most LINE_MAX characters before the newline. Host -> board letters keep the paper's: 'c' motion control,
'd' one-button harvest (2.8.3); board -> host: 'A' acknowledgement (present joint positions and each servo's
error byte), 'N' refusal, 'D' harvest finished, 'B' boot.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from palmpick.errors import PalmpickError
from palmpick.link.crc import crc16_ccitt

LINE_MAX = 120
COMMANDS = frozenset("cdzrbsxuvp")  # u: reset the latched stop (docs/protocol.md)
_KEY = re.compile(r"^[a-z0-9_]{1,10}$")
_INT = re.compile(r"^-?[0-9]{1,9}$")

# Flags of every 'A' line (firmware/core/controller.hpp AckFlag).
FLAG_KNIFE = 0x01
FLAG_HOLD = 0x02  # the watchdog holds the arm
FLAG_FAULT = 0x04  # a servo reported overload or overheating
FLAG_MOVING = 0x08
FLAG_PARAMS = 0x10  # the host's parameters are set and consistent
FLAG_STOPPED = 0x20  # the stop is latched (since boot or an x, until u)
FLAG_BUS = 0x40  # a servo did not answer the last read
FLAG_NAMES = {
    FLAG_KNIFE: "knife_on",
    FLAG_HOLD: "watchdog_hold",
    FLAG_FAULT: "servo_fault",
    FLAG_MOVING: "moving",
    FLAG_PARAMS: "params_set",
    FLAG_STOPPED: "stopped",
    FLAG_BUS: "servo_missing",
}


class LinkError(PalmpickError):
    """The link to the lower computer failed (timeouts after retries, a lost device)."""


class BadLine(LinkError):
    """A received line failed its CRC or its syntax: it is discarded, never believed."""


class Refused(PalmpickError):
    """The board refused a command ('N' reply): nothing was executed."""

    def __init__(self, seq: int, code: str, detail: str | None):
        self.seq, self.code, self.detail = seq, code, detail
        super().__init__(f"lower computer refused command {seq}: {code}" + (f" {detail}" if detail else ""))


def frame(body: str) -> bytes:
    """Appends the CRC and the newline; raises ValueError for a line the board would not take."""
    if not body.isascii() or any(not 0x20 <= ord(ch) <= 0x7E for ch in body):
        raise ValueError(f"line must be printable ASCII: {body!r}")
    line = f"{body}*{crc16_ccitt(body.encode()):04X}"
    if len(line) > LINE_MAX:
        raise ValueError(f"line of {len(line)} characters exceeds the protocol's {LINE_MAX}")
    return (line + "\n").encode()


def encode(letter: str, seq: int, args: tuple[int, ...] = (), pairs: dict[str, int] | None = None) -> bytes:
    if letter not in COMMANDS:
        raise ValueError(f"unknown command letter {letter!r}")
    if not 0 <= seq <= 65535:
        raise ValueError(f"seq {seq} outside 0..65535")
    parts = [letter, str(seq)]
    for a in args:
        if isinstance(a, bool) or not isinstance(a, int) or not _INT.match(str(a)):
            raise ValueError(f"argument {a!r} is not an integer of at most 9 digits")
        parts.append(str(a))
    for k, v in (pairs or {}).items():
        if not _KEY.match(k):
            raise ValueError(f"parameter key {k!r} is not [a-z0-9_]{{1,10}}")
        if isinstance(v, bool) or not isinstance(v, int) or not _INT.match(str(v)):
            raise ValueError(f"parameter {k}={v!r} is not an integer of at most 9 digits")
        parts.append(f"{k}={v}")
    return frame(" ".join(parts))


@dataclass(frozen=True)
class Reply:
    kind: str  # 'A', 'N', 'D', 'B'
    seq: int
    phase: str | None = None
    flags: int = 0
    positions_cdeg: tuple[int | None, ...] = ()  # servo angles, 0.01 deg; None: the servo did not answer
    errors: tuple[int | None, ...] = ()  # Protocol 1.0 status error bytes
    extras: dict[str, str] = field(default_factory=dict)
    code: str | None = None  # 'N': why; 'D': done / aborted
    detail: str | None = None  # 'N': which field; 'D': picks done or the abort reason
    raw: str = ""

    @property
    def flag_names(self) -> tuple[str, ...]:
        return tuple(name for bit, name in FLAG_NAMES.items() if self.flags & bit)


def check_crc(line: bytes) -> str:
    """Strips and verifies '*CRC'; returns the body or raises BadLine."""
    text = line.rstrip(b"\r\n")
    if len(text) > LINE_MAX:
        raise BadLine(f"line of {len(text)} characters exceeds {LINE_MAX}")
    try:
        s = text.decode("ascii")
    except UnicodeDecodeError as exc:
        raise BadLine(f"non-ASCII bytes in {text!r}") from exc
    if len(s) < 6 or s[-5] != "*":
        raise BadLine(f"no CRC in {s!r}")
    body, crc = s[:-5], s[-4:]
    try:
        value = int(crc, 16)
    except ValueError as exc:
        raise BadLine(f"bad CRC digits in {s!r}") from exc
    # upper case only, as the board sends it: a flipped case bit must not leave an altered line valid
    if not all(ch in "0123456789ABCDEF" for ch in crc) or crc16_ccitt(body.encode()) != value:
        raise BadLine(f"CRC mismatch in {s!r}")
    return body


def _int(tok: str, what: str, line: str) -> int:
    if not _INT.match(tok):
        raise BadLine(f"{what} {tok!r} is not an integer in {line!r}")
    return int(tok)


def parse_reply(line: bytes) -> Reply:
    body = check_crc(line)
    toks = body.split(" ")
    if len(toks) < 2 or len(toks[0]) != 1:
        raise BadLine(f"malformed reply {body!r}")
    kind = toks[0]
    seq = _int(toks[1], "seq", body)
    if kind == "A":
        if len(toks) < 12:
            raise BadLine(f"short acknowledgement {body!r}")
        phase = toks[2]
        try:
            flags = int(toks[3], 16)
        except ValueError as exc:
            raise BadLine(f"bad flags in {body!r}") from exc
        pos = tuple(None if t == "x" else _int(t, "position", body) for t in toks[4:8])
        errs: list[int | None] = []
        for t in toks[8:12]:
            if t == "x":
                errs.append(None)
            elif len(t) == 2 and all(ch in "0123456789abcdef" for ch in t):
                errs.append(int(t, 16))
            else:
                raise BadLine(f"bad error byte {t!r} in {body!r}")
        extras = {}
        for t in toks[12:]:
            k, sep, v = t.partition("=")
            if not sep:
                raise BadLine(f"bad extra {t!r} in {body!r}")
            extras[k] = v
        return Reply("A", seq, phase, flags, pos, tuple(errs), extras, raw=body)
    if kind == "N":
        if len(toks) not in (3, 4):
            raise BadLine(f"malformed refusal {body!r}")
        return Reply("N", seq, code=toks[2], detail=toks[3] if len(toks) == 4 else None, raw=body)
    if kind == "D":
        if len(toks) != 4 or toks[2] not in ("done", "aborted"):
            raise BadLine(f"malformed harvest report {body!r}")
        return Reply("D", seq, code=toks[2], detail=toks[3], raw=body)
    if kind == "B":
        extras = dict(t.partition("=")[::2] for t in toks[2:])
        return Reply("B", seq, extras=extras, raw=body)
    raise BadLine(f"unknown reply kind {kind!r} in {body!r}")
