"""The wire of remote operation: envelopes, hand bodies, images and key expressions (docs/remote.md)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from palmpick.hand.frame import Hand, HandFrame, InteractionBox
from palmpick.remote import keys
from palmpick.remote.messages import (
    MAX_BYTES,
    MessageError,
    Sender,
    decode,
    decode_image,
    encode_image,
    frame_from_hand_body,
    hand_body,
)


def _hand(palm=(10.0, 200.0, -5.0), side="right", conf=0.9) -> Hand:
    return Hand(
        id=7,
        side=side,
        confidence=conf,
        palm_position=palm,
        palm_velocity=(0, 0, 0),
        palm_normal=None,
        direction=None,
        grab_strength=0.1,
        pinch_strength=0.2,
    )


def test_envelope_round_trip_and_sequence_per_kind():
    s = Sender("op-a")
    a, b, c = s.envelope("hand", {}), s.envelope("hand", {}), s.envelope("event", {})
    assert (a.seq, b.seq, c.seq) == (1, 2, 1)
    env = decode(s.encode("hand", {"x": 1}, t_ns=123))
    assert (env.kind, env.src, env.session, env.seq, env.t_ns, env.body) == (
        "hand",
        "op-a",
        s.session,
        3,
        123,
        {"x": 1},
    )
    assert Sender("op-a").session != s.session  # a restarted sender starts a new sequence


@pytest.mark.parametrize(
    "raw, what",
    [
        (b"\xff\xfe", "not JSON"),
        (b"[1, 2]", "object"),
        (b'{"v": 2, "kind": "hand"}', "version"),
        (
            b'{"v": 1, "kind": "teleport", "src": "a", "session": "s", "seq": 1, "t_ns": 0, "body": {}}',
            "kind",
        ),
        (b'{"v": 1, "kind": "hand", "src": "a", "session": "s", "seq": 0, "t_ns": 0, "body": {}}', "seq"),
        (b'{"v": 1, "kind": "hand", "src": "a", "session": "s", "seq": true, "t_ns": 0, "body": {}}', "seq"),
        (b'{"v": 1, "kind": "hand", "src": "", "session": "s", "seq": 1, "t_ns": 0, "body": {}}', "src"),
        (b'{"v": 1, "kind": "hand", "src": "a", "session": "s", "seq": 1, "t_ns": 0, "body": []}', "body"),
        (b'{"v": 1, "kind": "hand", "src": "a", "session": "s", "seq": 1, "t_ns": NaN, "body": {}}', "NaN"),
    ],
)
def test_malformed_envelopes_are_refused_with_a_reason(raw, what):
    with pytest.raises(MessageError, match=what):
        decode(raw)


def test_oversized_message_is_refused_before_parsing():
    with pytest.raises(MessageError, match="exceeds"):
        decode(b" " * (MAX_BYTES + 1))


def test_wrong_kind_for_the_key_is_refused():
    with pytest.raises(MessageError, match="expected a hand"):
        decode(Sender("a").encode("event", {}), "hand")


def test_nan_is_never_sent():
    with pytest.raises(MessageError):
        Sender("a").encode("hand", {"palm_mm": [math.nan, 0.0, 0.0]})


def test_hand_body_carries_the_filtered_palm_and_the_robot_rebuilds_the_frame():
    box = InteractionBox((0.0, 200.0, 0.0), (235.247, 235.247, 147.751))
    frame = HandFrame(1_000_123, 42, (_hand(),), box)
    body = hand_body(frame, frame.hands[0], np.array([11.0, 201.0, -4.0]))
    body = json.loads(json.dumps(body))  # through JSON as on the wire
    back = frame_from_hand_body(body)
    assert back.timestamp_us == 1_000_123 and back.frame_id == 42
    assert back.hands[0].palm_position == (11.0, 201.0, -4.0)  # the filtered palm steers, not the raw one
    assert back.hands[0].side == "right" and back.hands[0].confidence == pytest.approx(0.9)
    assert back.interaction_box == box
    assert body["palm_raw_mm"] == [10.0, 200.0, -5.0]


def test_no_hand_in_view_gives_a_frame_without_hands():
    frame = HandFrame(5, 1, ())
    back = frame_from_hand_body(hand_body(frame, None, None))
    assert back.hands == () and back.timestamp_us == 5


@pytest.mark.parametrize(
    "patch, what",
    [
        ({"palm_mm": [1.0, 2.0]}, "palm_mm"),
        ({"palm_mm": [1.0, "x", 3.0]}, "palm_mm"),
        ({"present": "yes"}, "present"),
        ({"side": "middle"}, "side"),
        ({"t_dev_us": 1.5}, "t_dev_us"),
        ({"box": {"center": [0, 0, 0], "size": [0, 1, 1]}}, "box.size"),
        ({"confidence": True}, "confidence"),
    ],
)
def test_bad_hand_bodies_are_refused(patch, what):
    body = hand_body(HandFrame(5, 1, (_hand(),)), _hand(), (1.0, 2.0, 3.0)) | patch
    with pytest.raises(MessageError, match=what):
        frame_from_hand_body(body)


def test_camera_image_round_trip_and_truncation():
    img = (np.arange(12 * 16 * 3) % 251).astype(np.uint8).reshape(12, 16, 3)
    data = encode_image("r1", 3, img)
    head, back = decode_image(data)
    assert head["seq"] == 3 and head["src"] == "r1"
    np.testing.assert_array_equal(back, img)
    with pytest.raises(MessageError, match="bytes"):
        decode_image(data[:-1])
    with pytest.raises(MessageError, match="header"):
        decode_image(b"no header at all")


def test_keys_name_each_operator_below_its_own_subtree():
    assert keys.operator_key("r1", "op-a", "hand") == "palmpick/robot/r1/op/op-a/hand"
    assert keys.all_operators("r1", "hand") == "palmpick/robot/r1/op/*/hand"
    assert keys.parse_operator_key("r1", "palmpick/robot/r1/op/op-a/hand") == ("op-a", "hand")
    assert keys.state("r1", "joints/state") == "palmpick/robot/r1/state/joints/state"
    assert keys.parse_robot("palmpick/robot/r7/alive") == "r7"
    with pytest.raises(ValueError):
        keys.parse_operator_key("r1", "palmpick/robot/r2/op/op-a/hand")
    for bad in ("", "a/b", "*", "op$", "x" * 64, "-lead"):
        with pytest.raises(ValueError):
            keys.check_name(bad)
    with pytest.raises(ValueError, match="unknown state topic"):
        keys.state("r1", "secrets")
