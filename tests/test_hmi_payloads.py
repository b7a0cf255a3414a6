"""The interface reads each payload it draws once, into a dataclass (hmi/payloads.py): a payload of the
wrong shape is None (the page keeps what it drew), never a half-read dict."""

from __future__ import annotations

import math

from palmpick.hmi.payloads import Joints, PickDone, Target, collaborative


def test_joints_are_four_finite_numbers():
    assert Joints.read({"joints_deg": [90, 63.2, -115.4, 52.2]}) == Joints((90.0, 63.2, -115.4, 52.2))
    assert Joints.read({"joints_deg": (1.0, 2.0, 3.0, 4.0)}).joints_deg == (1.0, 2.0, 3.0, 4.0)
    for bad in (
        None,
        {},
        {"joints_deg": [1, 2, 3]},
        {"joints_deg": [1, 2, 3, math.nan]},
        {"joints_deg": [1, 2, 3, True]},
        {"joints_deg": "1 2 3 4"},
    ):
        assert Joints.read(bad) is None, bad


def test_target_and_its_reachability():
    assert Target.read({"target_m": [0.0, 0.3, 0.1]}) == Target((0.0, 0.3, 0.1), True)
    assert Target.read({"target_m": [0.0, 0.6, 0.1], "reachable": False}).reachable is False
    assert Target.read({"target_m": [0.0, 0.3]}) is None
    assert Target.read(None) is None


def test_a_done_pick_names_its_fruit():
    assert PickDone.read({"result": "done", "fruit": "fruit3"}) == PickDone("fruit3")
    assert PickDone.read({"result": "done"}) == PickDone(None)
    assert PickDone.read({"result": None, "fruit": "fruit3"}) is None  # the trigger, not the end
    assert PickDone.read(None) is None


def test_the_collaborative_switch():
    assert collaborative({"mode": "ready", "collaborative": True}) is True
    assert collaborative({"mode": "zero", "collaborative": 0}) is False
    assert collaborative({"mode": "zero"}) is None and collaborative(None) is None
