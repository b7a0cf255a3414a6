"""The host side of the line protocol: CRC, framing, reply parsing, and the parameters sent at connect."""

from __future__ import annotations

import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from palmpick.link.codec import LINE_MAX, BadLine, encode, frame, parse_reply
from palmpick.link.crc import crc16_ccitt
from palmpick.link.params import PARAM_KEYS, board_params, param_lines, params_hash


def test_crc_check_value():
    assert crc16_ccitt(b"123456789") == 0x29B1  # CRC-16/CCITT-FALSE catalogue value
    assert crc16_ccitt(b"") == 0xFFFF


def test_encode_control_line():
    line = encode("c", 17, (9000, 9000, -4500, 0, 6000))
    body, _, tail = line.decode().rstrip("\n").partition("*")
    assert body == "c 17 9000 9000 -4500 0 6000"
    assert int(tail, 16) == crc16_ccitt(body.encode())
    assert line.endswith(b"\n")


@pytest.mark.parametrize(
    "bad",
    [
        lambda: encode("q", 1),
        lambda: encode("c", 70000, (1, 2, 3, 4, 5)),
        lambda: encode("c", 1, (1.5, 2, 3, 4, 5)),
        lambda: encode("c", 1, (10**10, 2, 3, 4, 5)),
        lambda: encode("p", 1, pairs={"T_CUT": 1}),
        lambda: frame("x" * LINE_MAX),
        lambda: frame("c 1 é"),
    ],
)
def test_encode_refuses_what_the_board_would_refuse(bad):
    with pytest.raises(ValueError):
        bad()


def test_parse_ack_status_and_refusal():
    a = parse_reply(frame("A 5 cutting 31 9000 x -15000 0 00 x 20 04 g=2000 n=3"))
    assert a.kind == "A" and a.seq == 5 and a.phase == "cutting"
    assert a.positions_cdeg == (9000, None, -15000, 0)
    assert a.errors == (0, None, 0x20, 0x04)
    assert a.extras == {"g": "2000", "n": "3"}
    assert set(a.flag_names) == {"knife_on", "params_set", "stopped"}
    n = parse_reply(frame("N 7 range 3"))
    assert (n.kind, n.seq, n.code, n.detail) == ("N", 7, "range", "3")
    d = parse_reply(frame("D 9 aborted watchdog"))
    assert (d.code, d.detail) == ("aborted", "watchdog")


@given(st.integers(0, 60), st.integers(0, 255))
def test_any_single_byte_corruption_of_a_reply_is_rejected(pos, value):
    good = frame("A 4242 idle 10 9000 -4500 -12000 300 00 00 00 00")
    i = pos % (len(good) - 1)  # not the newline
    assume(good[i] != value and value != ord("\n"))  # a real corruption, not a no-op or a line break
    bad = good[:i] + bytes([value]) + good[i + 1 :]
    with pytest.raises(BadLine):
        parse_reply(bad)


def test_board_params_apply_the_calibration(config):
    p = board_params(config)
    assert tuple(p) == PARAM_KEYS
    # waist: D-H [0, 180] with offset 90 -> servo [-90, 90] deg; elbow [-150, 0] with offset 0
    assert (p["lo1"], p["hi1"]) == (-9000, 9000)
    assert (p["lo3"], p["hi3"]) == (-15000, 0)
    lo4, hi4 = config.arm.joints[3].limits_deg
    assert (p["lo4"], p["hi4"]) == (round(lo4 * 100), round(hi4 * 100))
    assert [p[f"id{i}"] for i in range(1, 5)] == [j.id for j in config.arm.joints]
    assert [p[f"mdl{i}"] for i in range(1, 5)] == [29, 29, 29, 12]  # MX-28 x3, AX-12A
    assert p["t_cut"] == config.pick.cut_ms and p["knife_max"] == config.pick.knife_max_on_ms
    assert p["baud"] == config.bus.baud
    assert p["cfg"] == int(config.hash[:7], 16)


def test_param_lines_fit_and_cover_every_key(config):
    p = board_params(config)
    lines = param_lines(p, 100)
    seen = {}
    for seq, line in lines:
        assert len(line) - 1 <= LINE_MAX
        toks = line.decode().rstrip("\n").rpartition("*")[0].split(" ")
        assert toks[0] == "p" and int(toks[1]) == seq
        assert 1 <= len(toks) - 2 <= 8
        seen.update(dict(t.split("=") for t in toks[2:]))
    assert {k: int(v) for k, v in seen.items()} == p
    assert [s for s, _ in lines] == list(range(100, 100 + len(lines)))


def test_params_hash_is_fnv1a_over_the_table():
    values = dict.fromkeys(PARAM_KEYS, 0)
    text = "".join(f"{k}=0\n" for k in PARAM_KEYS).encode()
    h = 2166136261
    for b in text:
        h = ((h ^ b) * 16777619) % 2**32
    assert params_hash(values) == h
    values["t_cut"] = 1
    assert params_hash(values) != h
