"""parse_frame: what a good frame becomes, and the clear error every kind of bad frame gets."""

from __future__ import annotations

import copy
import json
import math

import pytest

try:  # tests/ is a package when it has __init__.py, a plain folder otherwise
    from tests.hand_fixtures import data_file
except ImportError:
    from hand_fixtures import data_file

from palmpick.hand.intake import FrameIntake
from palmpick.hand.parse import FrameError, parse_frame


@pytest.fixture(scope="module")
def v6() -> dict:
    return json.loads(data_file("leapjs-playback/decoded/three-claps.json").read_text())["frames"][0]


def test_a_v6_frame_becomes_a_handframe(v6):
    f = parse_frame(v6)
    assert f.frame_id == v6["id"] and f.timestamp_us == v6["timestamp"]
    assert {h.side for h in f.hands} == {"left", "right"}
    left = f.hand("left")
    raw = next(h for h in v6["hands"] if h["type"] == "left")
    assert left.palm_position == tuple(raw["palmPosition"])
    assert left.palm_velocity == tuple(raw["palmVelocity"])
    assert left.stabilized_palm_position == tuple(raw["stabilizedPalmPosition"])
    assert left.confidence == raw["confidence"] and left.grab_strength == raw["grabStrength"]
    assert [x.type for x in left.fingers] == [0, 1, 2, 3, 4]
    p = next(p for p in v6["pointables"] if p["handId"] == raw["id"] and p["type"] == 1)
    index = left.fingers[1]
    assert index.tip_position == tuple(p["tipPosition"]) and index.extended == p["extended"]
    assert f.interaction_box.center == (0, 200, 0)


def _mutate(frame: dict, path: tuple, value) -> dict:
    out = copy.deepcopy(frame)
    node = out
    for k in path[:-1]:
        node = node[k]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return out


@pytest.mark.parametrize(
    ("path", "value", "reason", "field"),
    [
        (("hands", 0, "palmPosition"), KeyError, "missing_field", "hands[0]"),
        (("hands", 0, "palmPosition", 1), math.nan, "non_finite", "hands[0].palmPosition[1]"),
        (("hands", 0, "palmPosition", 2), math.inf, "non_finite", "hands[0].palmPosition[2]"),
        (("hands", 0, "palmPosition", 0), 1e6, "absurd", "hands[0].palmPosition"),
        (("hands", 0, "palmPosition"), [1, 2], "bad_type", "hands[0].palmPosition"),
        (("hands", 0, "palmPosition", 0), "12", "bad_type", "hands[0].palmPosition[0]"),
        (("hands", 0, "palmVelocity", 0), 1e7, "absurd", "hands[0].palmVelocity"),
        (("hands", 0, "palmNormal"), [0, 0, 0], "absurd", "hands[0].palmNormal"),
        (("hands", 0, "confidence"), 1.5, "out_of_range", "hands[0].confidence"),
        (("hands", 0, "type"), "middle", "bad_type", "hands[0].type"),
        (("hands", 1, "id"), None, "bad_type", "hands[1].id"),
        (("pointables", 3, "tipPosition", 0), math.nan, "non_finite", "pointables[3].tipPosition[0]"),
        (("pointables", 3, "type"), 7, "out_of_range", "pointables[3].type"),
        (("pointables", 3, "handId"), KeyError, "missing_field", "pointables[3]"),
        (("timestamp",), KeyError, "missing_field", "timestamp"),
        (("timestamp",), -5, "out_of_range", "timestamp"),
        (("id",), 1.5, "bad_type", "id"),
        (("hands",), {"a": 1}, "bad_type", "hands"),
        (("interactionBox", "size"), [0, 1, 1], "out_of_range", "interactionBox.size"),
        (("gestures",), [1], "bad_type", "gestures"),
    ],
)
def test_a_bad_frame_raises_frame_error_naming_the_field(v6, path, value, reason, field):
    with pytest.raises(FrameError) as err:
        parse_frame(_mutate(v6, path, value))
    assert err.value.reason == reason
    assert str(err.value).startswith(field + ":")


def test_duplicate_hand_ids_and_finger_types_are_errors(v6):
    bad = _mutate(v6, ("hands", 1, "id"), v6["hands"][0]["id"])
    with pytest.raises(FrameError, match="share an id"):
        parse_frame(bad)
    hid = v6["pointables"][0]["handId"]
    same = [i for i, p in enumerate(v6["pointables"]) if p["handId"] == hid]
    bad = _mutate(v6, ("pointables", same[1], "type"), v6["pointables"][same[0]]["type"])
    with pytest.raises(FrameError, match="two fingers of one type"):
        parse_frame(bad)


def test_unattached_pointables_and_tools_are_not_fingers(v6):
    f = copy.deepcopy(v6)
    f["pointables"][0]["handId"] = -1  # README: pointables with handId -1 occur
    f["pointables"][5]["tool"] = True
    f["pointables"].append(dict(f["pointables"][1], handId=999, id=9999))  # a hand not in this frame
    hands = parse_frame(f).hands
    assert sum(len(h.fingers) for h in hands) == 8


def test_a_frame_with_no_hand_is_valid():
    f = parse_frame({"id": 5, "timestamp": 10, "hands": [], "pointables": []})
    assert f.hands == () and f.interaction_box is None


def test_not_an_object():
    for bad in (None, [1], "frame", 3):
        with pytest.raises(FrameError) as err:
            parse_frame(bad)
        assert err.value.reason == "not_object"


def test_intake_counts_and_keeps_the_stream_going(v6):
    intake = FrameIntake()
    later = dict(v6, id=v6["id"] + 1, timestamp=v6["timestamp"] + 9000)
    msgs = [
        {"version": 6},
        v6,
        _mutate(v6, ("hands", 0, "palmPosition", 0), math.nan),
        v6,
        later,
        {"event": {"type": "deviceEvent", "state": {"streaming": True}}},
        "junk",
    ]
    out = [intake.accept(m) for m in msgs]
    assert [f is not None for f in out] == [False, True, False, False, True, False, False]
    assert intake.version == 6 and intake.events == [{"type": "deviceEvent", "state": {"streaming": True}}]
    s = intake.stats
    assert (s.frames, s.dropped, s.other) == (2, 3, 2)
    assert s.reasons == {"non_finite": 1, "out_of_order": 1, "not_object": 1}


def test_gestures_are_checked_too():
    flap = json.loads(data_file("leapjs-playback/decoded/flapping.json").read_text())["frames"]
    frame = next(f for f in flap if any(g["type"] == "keyTap" for g in f["gestures"]))
    assert parse_frame(frame).gestures
    i = next(i for i, g in enumerate(frame["gestures"]) if g["type"] == "keyTap")
    with pytest.raises(FrameError, match=rf"gestures\[{i}\]\.position\[0\]: not finite"):
        parse_frame(_mutate(frame, ("gestures", i, "position", 0), math.nan))
    with pytest.raises(FrameError, match=rf"gestures\[{i}\]\.type"):
        parse_frame(_mutate(frame, ("gestures", i, "type"), KeyError))
    with pytest.raises(FrameError, match=rf"gestures\[{i}\]\.duration"):
        parse_frame(_mutate(frame, ("gestures", i, "duration"), math.inf))
