"""Dynamixel Protocol 1.0 packets in pure Python (ROBOTIS e-manual, "Protocol 1.0"), no hardware needed.

    instruction  FF FF ID LEN INST P1..PN CHK      LEN = N + 2
    status       FF FF ID LEN ERR  P1..PN CHK
    CHK = low byte of ~(ID + LEN + INST/ERR + sum(P))

PING, READ, WRITE, SYNC_WRITE (and BULK_READ on MX). There is no SYNC_READ in Protocol 1.0: reading N servos
is N round trips. The same layout is implemented in C++ in firmware/core/dxl_protocol1.cpp.
"""

from __future__ import annotations

from dataclasses import dataclass

BROADCAST_ID = 0xFE
MAX_ID = 253

PING, READ, WRITE, REG_WRITE, ACTION, FACTORY_RESET, SYNC_WRITE, BULK_READ = (
    0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x83, 0x92,
)  # fmt: skip

# Status error byte bits (e-manual Protocol 1.0, "Status Packet").
ERROR_BITS = {
    0x01: "input_voltage",
    0x02: "angle_limit",
    0x04: "overheating",
    0x08: "range",
    0x10: "checksum",
    0x20: "overload",
    0x40: "instruction",
}


class PacketError(ValueError):
    """A malformed or corrupted Protocol 1.0 packet."""


def checksum(body: bytes) -> int:
    """body = ID, LEN, INST/ERR, params."""
    return (~sum(body)) & 0xFF


def packet(dxl_id: int, code: int, params: bytes = b"") -> bytes:
    if not 0 <= dxl_id <= 0xFE:
        raise ValueError(f"id {dxl_id} outside 0..254")
    if len(params) > 250:
        raise ValueError("too many parameters for one packet")
    body = bytes([dxl_id, len(params) + 2, code]) + bytes(params)
    return b"\xff\xff" + body + bytes([checksum(body)])


def ping(dxl_id: int) -> bytes:
    return packet(dxl_id, PING)


def read(dxl_id: int, address: int, length: int) -> bytes:
    return packet(dxl_id, READ, bytes([address, length]))


def write(dxl_id: int, address: int, data: bytes) -> bytes:
    return packet(dxl_id, WRITE, bytes([address]) + bytes(data))


def sync_write(address: int, data: dict[int, bytes]) -> bytes:
    """One packet for many servos (no reply): addr, L, then [id, L bytes] per servo; LEN = (L + 1) N + 4."""
    lengths = {len(v) for v in data.values()}
    if len(lengths) != 1:
        raise ValueError("SYNC_WRITE needs the same data length for every servo")
    (n,) = lengths
    params = bytes([address, n]) + b"".join(bytes([i]) + bytes(v) for i, v in data.items())
    return packet(BROADCAST_ID, SYNC_WRITE, params)


@dataclass(frozen=True)
class Status:
    id: int
    error: int
    params: bytes

    @property
    def errors(self) -> tuple[str, ...]:
        return tuple(name for bit, name in ERROR_BITS.items() if self.error & bit)


def parse(data: bytes) -> tuple[Status, bytes]:
    """The first packet in data (after any garbage) and the bytes after it; PacketError if corrupt."""
    i = data.find(b"\xff\xff")
    if i < 0:
        raise PacketError("no FF FF header")
    j = i + 2
    while j < len(data) and data[j] == 0xFF:
        j += 1
    if len(data) < j + 2:
        raise PacketError("truncated packet")
    dxl_id, length = data[j], data[j + 1]
    if length < 2:
        raise PacketError(f"LEN {length} < 2")
    end = j + 2 + length
    if len(data) < end:
        raise PacketError("truncated packet")
    body = data[j : end - 1]
    if checksum(body) != data[end - 1]:
        raise PacketError(f"checksum {data[end - 1]:#04x} != {checksum(body):#04x}")
    return Status(dxl_id, data[j + 2], bytes(data[j + 3 : end - 1])), data[end:]


def u16(b: bytes) -> int:
    return b[0] | (b[1] << 8)


def le16(v: int) -> bytes:
    return bytes([v & 0xFF, (v >> 8) & 0xFF])


def baud_register(bps: int) -> int:
    """Baud Rate register (addr 4): bps = 2,000,000 / (value + 1); the nearest value within 3 %."""
    value = round(2_000_000 / bps) - 1
    if not 0 <= value <= 254 or abs(2_000_000 / (value + 1) - bps) > 0.03 * bps:
        raise ValueError(f"{bps} bps is not a Protocol 1.0 baud rate")
    return value


def register_baud(value: int) -> float:
    return 2_000_000 / (value + 1)
