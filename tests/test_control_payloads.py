"""The loop's event payloads (control/payloads.py): typed where they are made, JSON only at the boundary.

`to_json` must give the recording format of docs/sessions.md key for key (recordings made before the
payloads were typed read the same: record/ and `palmpick report` read JSON), and `from_json`, the check of
another process's JSON (a remote robot's state messages), must refuse what its topic does not carry and
change nothing.
"""

from __future__ import annotations

import json
import math

import pytest

from palmpick.control.payloads import (
    TYPED_TOPICS,
    AssistState,
    Connection,
    Hold,
    JointsAck,
    JointsCommand,
    JointsState,
    ModeChange,
    PayloadError,
    PickFinished,
    PickRefused,
    PickTriggered,
    RobotModeChange,
    SettingChanged,
    StateReport,
    StopReset,
    StopSet,
    Target,
    from_json,
    to_json,
)

TRIGGER = {"type": "pick", "timestamp": 5, "fingers": [1], "gesture": "double_tap", "hand": 1}
# (the typed payload, the dict the loop published before it was typed: the recording format)
FORMAT = [
    (
        JointsCommand((90.0, 63.2, -115.4, 52.2), 60.0, False, None),
        {"joints_deg": [90.0, 63.2, -115.4, 52.2], "speed_deg_s": 60.0, "held": False, "reason": None},
    ),
    (
        JointsState((1.0, 2.0, 3.0, 4.0), "cutting"),
        {"joints_deg": [1.0, 2.0, 3.0, 4.0], "pick_phase": "cutting"},
    ),
    (
        StateReport((1.0, 2.0, 3.0, 4.0), "idle", 2, None, False),
        {
            "joints_deg": [1.0, 2.0, 3.0, 4.0],
            "pick_phase": "idle",
            "picks_done": 2,
            "fruit_held": None,
            "knife_on": False,
        },
    ),
    (
        JointsAck(7, 0.92, (1.0, 2.0, 3.0, 4.0), (0,)),
        {"seq": 7, "response_ms": 0.92, "joints_deg": [1.0, 2.0, 3.0, 4.0], "error_bits": [0]},
    ),
    (
        Target((0.0, 0.34, 0.09), (False, True, False), False, "theta3_range"),
        {
            "target_m": [0.0, 0.34, 0.09],
            "clamped": [False, True, False],
            "reachable": False,
            "reason": "theta3_range",
        },
    ),
    (PickTriggered(TRIGGER, True), {"trigger": TRIGGER, "accepted": True}),
    (PickTriggered(TRIGGER, False, "moving"), {"trigger": TRIGGER, "accepted": False, "reason": "moving"}),
    (PickFinished("done", True), {"result": "done", "fruit_held": True}),
    (PickFinished("aborted", None), {"result": "aborted", "fruit_held": None}),
    (ModeChange("ready", True), {"mode": "ready", "collaborative": True}),
    (ModeChange("ready", True, tracking=True), {"mode": "ready", "tracking": True, "collaborative": True}),
    (
        RobotModeChange("idle", False, robot="sim (MuJoCo)"),
        {"mode": "idle", "collaborative": False, "robot": "sim (MuJoCo)"},
    ),
    (
        RobotModeChange("stopped", False, robot=None),
        {"mode": "stopped", "collaborative": False, "robot": None},
    ),
    (SettingChanged("moving_speed_deg_s", 30.0), {"setting": "moving_speed_deg_s", "value": 30.0}),
    (Hold("emergency_stop"), {"hold": "emergency_stop"}),
    (
        Hold("operator_silent", {"silent_ms": 131.2, "tick_late_ms": 0.4}),
        {"hold": "operator_silent", "silent_ms": 131.2, "tick_late_ms": 0.4},
    ),
    (PickRefused("moving"), {"refused": "pick", "reason": "moving"}),
    (StopSet("emergency stop"), {"latched": True, "cause": "emergency stop"}),
    (
        StopReset("emergency stop", "operator"),
        {"latched": False, "cleared": "emergency stop", "by": "operator"},
    ),
    (
        Connection("connected", "sim", "sim (MuJoCo)"),
        {"event": "connected", "robot": "sim", "name": "sim (MuJoCo)"},
    ),
    (
        Connection("lost", "serial:/dev/ttyACM0", "lower", "EOF"),
        {"event": "lost", "robot": "serial:/dev/ttyACM0", "name": "lower", "detail": "EOF"},
    ),
    (
        AssistState("snap", 0.6, "intent", 3, (0.05, 0.3, 0.12), 0.8),
        {
            "mode": "snap",
            "level": 0.6,
            "phase": "intent",
            "fruit": 3,
            "fruit_m": [0.05, 0.3, 0.12],
            "confidence": 0.8,
        },
    ),
    (
        AssistState("auto", 1.0, "cancelled", None, None, 0.0, "moved away"),
        {
            "mode": "auto",
            "level": 1.0,
            "phase": "cancelled",
            "fruit": None,
            "fruit_m": None,
            "confidence": 0.0,
            "reason": "moved away",
        },
    ),
]


@pytest.mark.parametrize(("event", "recorded"), FORMAT, ids=[type(e).__name__ for e, _ in FORMAT])
def test_the_json_form_is_the_recording_format_and_reads_back(event, recorded):
    assert to_json(event) == recorded
    assert list(to_json(event)) == list(recorded)  # in the same order too: the recorded bytes are the same
    assert json.loads(json.dumps(to_json(event))) == recorded  # plain JSON: lists, not tuples or enums
    assert from_json(event.topic, recorded) == event  # a remote robot's JSON gives the same event


def test_every_typed_topic_has_its_format_here():
    assert {e.topic for e, _ in FORMAT} == TYPED_TOPICS


def test_a_dict_payload_is_its_own_json():
    palm = {"palm": [0.0, 200.0, 0.0]}
    assert to_json(palm) is palm and from_json("hand/filtered", palm) is palm


@pytest.mark.parametrize(
    ("topic", "bad", "why"),
    [
        ("joints/state", {"joints_deg": [1, 2, 3], "pick_phase": "idle"}, "joints_deg must be 4"),
        ("joints/state", {"joints_deg": [1, 2, 3, math.nan], "pick_phase": "idle"}, "finite"),
        ("joints/state", {"joints_deg": [1, 2, 3, True], "pick_phase": "idle"}, "finite numbers"),
        ("joints/state", {"joints_deg": "1 2 3 4", "pick_phase": "idle"}, "joints_deg"),
        ("joints/state", {"joints_deg": [1, 2, 3, 4]}, "pick_phase must be str"),
        (
            "joints/state",
            {"joints_deg": [1, 2, 3, 4], "pick_phase": "idle", "picks_done": True, "knife_on": False},
            "picks_done must be int",
        ),
        ("joints/command", {"joints_deg": [1, 2, 3, 4], "speed_deg_s": math.inf, "held": False}, "speed"),
        ("target", {"target_m": [0.0, 0.3], "clamped": [False] * 3, "reachable": True}, "target_m"),
        ("target", {"target_m": [0.0, 0.3, 0.1], "clamped": [0, 0, 0], "reachable": True}, "clamped"),
        ("target", {"target_m": [0.0, 0.3, 0.1], "clamped": [False] * 3, "reachable": 1}, "reachable"),
        ("pick", {"trigger": "double tap", "accepted": True}, "trigger must be dict"),
        ("pick", {"fruit_held": True}, "result must be str"),
        ("mode", {"mode": "ready"}, "collaborative must be bool"),
        ("safety", {"refused": "knife", "reason": "x"}, "refused must be 'pick'"),
        ("stop", {"latched": "yes", "cause": "x"}, "latched must be bool"),
        ("stop", {"latched": False, "cleared": None}, "by must be str"),
        ("connection", {"event": "exploded", "robot": "sim", "name": "sim"}, "event must be one of"),
        (
            "joints/ack",
            {"seq": 1, "response_ms": 1.0, "joints_deg": [1, 2, 3, 4], "error_bits": [1.5]},
            "error_bits",
        ),
        ("mode", ["ready", True], "must be a JSON object"),
        ("assist", {"mode": "magnet", "level": 0.5, "phase": "idle"}, "mode must be one of"),
        ("assist", {"mode": "snap", "level": 1.5, "phase": "idle"}, "level must be a number in 0-1"),
        ("assist", {"mode": "snap", "level": math.nan, "phase": "idle"}, "level"),
        ("assist", {"mode": "snap", "level": 0.5, "phase": "cutting"}, "phase must be one of"),
        ("assist", {"mode": "auto", "level": 1, "phase": "intent", "fruit_m": [0, 1]}, "fruit_m must be 3"),
    ],
)
def test_another_processes_json_is_checked(topic, bad, why):
    before = json.dumps(bad)
    with pytest.raises(PayloadError, match=why):
        from_json(topic, bad)
    assert json.dumps(bad) == before  # refused, and left as it was
