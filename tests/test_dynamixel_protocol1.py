"""The Python Protocol 1.0 codec (no hardware) and the control tables as data."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from palmpick.arm.servos import servo_model
from palmpick.robots.dynamixel import protocol1 as p1
from palmpick.robots.dynamixel.control_table import control_table, model_by_number


def test_emanual_examples():
    # e-manual Protocol 1.0: WRITE example, PING and its status
    assert p1.write(1, 0x0C, bytes([0x64, 0xAA])) == bytes.fromhex("FFFF0105030C64AADC")
    assert p1.ping(1) == bytes.fromhex("FFFF010201FB")
    st_, rest = p1.parse(bytes.fromhex("FFFF010200FC"))
    assert (st_.id, st_.error, st_.params, rest) == (1, 0, b"", b"")
    assert p1.read(1, 36, 2) == bytes.fromhex("FFFF0104022402D2")


def test_sync_write_layout():
    pkt = p1.sync_write(30, {1: p1.le16(0x010) + p1.le16(0x150), 2: p1.le16(0x220) + p1.le16(0x360)})
    assert pkt[2] == p1.BROADCAST_ID and pkt[4] == p1.SYNC_WRITE
    assert pkt[3] == (4 + 1) * 2 + 4  # LEN = (L + 1) N + 4
    assert pkt[5:7] == bytes([30, 4])
    assert pkt[7] == 1 and pkt[12] == 2
    with pytest.raises(ValueError):
        p1.sync_write(30, {1: b"\x00", 2: b"\x00\x00"})


def test_status_error_bits_and_garbage():
    body = bytes([3, 4, 0x24, 0x00, 0x08])  # id 3, overload + overheating, 2 params
    pkt = b"\x00\x13\xff" + b"\xff\xff" + body + bytes([p1.checksum(body)]) + b"tail"
    status, rest = p1.parse(pkt)
    assert status.errors == ("overheating", "overload")
    assert status.params == b"\x00\x08" and rest == b"tail"


@given(st.integers(0, 253), st.integers(0, 255), st.binary(max_size=20), st.integers(0, 200))
def test_round_trip_and_single_bit_errors(dxl_id, code, params, bit):
    pkt = p1.packet(dxl_id, code, params)
    status, rest = p1.parse(pkt)
    assert (status.id, status.error, status.params, rest) == (dxl_id, code, params, b"")
    bit %= (len(pkt) - 2) * 8
    bad = bytearray(pkt)
    bad[2 + bit // 8] ^= 1 << (bit % 8)  # any bit after the header
    try:
        got, _ = p1.parse(bytes(bad))
    except p1.PacketError:
        return
    assert (got.id, got.error, got.params) != (dxl_id, code, params)  # never the same packet silently


def test_baud_register():
    assert p1.baud_register(1_000_000) == 1
    assert p1.baud_register(57_600) == 34  # 2 M / 35 = 57,143
    assert p1.baud_register(115_200) == 16
    assert p1.baud_register(9_600) == 207
    with pytest.raises(ValueError):
        p1.baud_register(300)


def test_control_tables_agree_with_the_servo_models():
    for name in ("MX-28", "AX-12A"):
        t = control_table(name)
        m = servo_model(name)
        assert t["model_number"].initial == m.model_number
        assert t["goal_position"].max == m.resolution - 1
        assert p1.register_baud(t["baud_rate"].initial) == pytest.approx(m.factory_baud, rel=0.01)
        assert t["present_position"].address == 36 and not t["present_position"].writable
        with pytest.raises(ValueError, match="read-only"):
            t["present_position"].check(1)
        with pytest.raises(ValueError, match="0..253"):
            t["id"].check(254)
    assert model_by_number(29) == "MX-28" and model_by_number(12) == "AX-12A" and model_by_number(311) is None
