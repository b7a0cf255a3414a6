"""Finger types inferred for protocol v1 data, measured on v6 recordings with `type` and `side` removed."""

from __future__ import annotations

import copy
import random
from pathlib import Path

import pytest

try:  # tests/ is a package when it has __init__.py, a plain folder otherwise
    from tests.hand_fixtures import data_file, need_data, recordings
except ImportError:
    from hand_fixtures import data_file, need_data, recordings

from palmpick.hand.fingers import FingerTyper, infer_types
from palmpick.hand.parse import parse_frame
from palmpick.hand.sources.formats import iter_messages

V6 = recordings("leapjs-*/decoded/*.json")


def _strip(msg: dict, side: bool) -> dict:
    out = copy.deepcopy(msg)
    for p in out.get("pointables", []):
        p.pop("type", None)
    if side:
        for h in out["hands"]:
            h.pop("type", None)
    return out


def _accuracy(path, strip_side: bool, hide: float = 0.0, seed: int = 0) -> float:
    rng = random.Random(seed)
    typer = FingerTyper()
    ok = total = 0
    for msg in iter_messages(path):
        truth = {f.id: f.type for h in parse_frame(msg).hands for f in h.fingers}
        m = _strip(msg, strip_side)
        if hide and rng.random() < hide:  # a finger or two out of view, as v1 data often has
            for _ in range(rng.randint(1, 2)):
                m["pointables"].pop(rng.randrange(len(m["pointables"])))
        for h in parse_frame(m, typer).hands:
            for f in h.fingers:
                total += 1
                ok += truth[f.id] == f.type
    return ok / total


def test_there_are_v6_recordings_to_measure_on():
    need_data()
    assert len(V6) == 12


@pytest.mark.parametrize("rel", V6, ids=lambda p: Path(p).name)
def test_types_inferred_without_type_or_side_match_the_device(rel):
    # Measured: 100 % on 10 files, 93.8 % on test-paddle (fists), 95.5 % on three-claps (claps)
    assert _accuracy(data_file(rel), strip_side=True) >= 0.93


def test_types_with_fingers_hidden_stay_right():
    need_data()
    accs = [_accuracy(data_file(p), strip_side=True, hide=0.3, seed=1) for p in V6]
    assert min(accs) >= 0.92 and sum(accs) / len(accs) >= 0.98


def test_stateless_inference_needs_five_fingers():
    need_data()
    msg = next(iter_messages(data_file("leapjs-playback/decoded/wave.json")))
    hand = parse_frame(msg).hands[0]
    m = _strip(msg, side=True)
    four = parse_frame(m).hands[0].fingers[:4]
    assert [f.type for f in infer_types(hand, list(four))] == [-1, -1, -1, -1]
    assert sorted(f.type for f in parse_frame(m).hands[0].fingers) == [0, 1, 2, 3, 4]


def test_a_right_hand_thumb_is_on_the_operators_left():
    # Physics of the hand frame: L = direction x normal points to -x for a palm-down hand; a right
    # hand's thumb sits at -x relative to its pinky.
    need_data()
    for msg in list(iter_messages(data_file("leapjs-plugins/decoded/finger-tap-54fps.json")))[:20]:
        h = parse_frame(_strip(msg, side=True)).hands[0]
        assert h.fingers[0].tip_position[0] < h.fingers[4].tip_position[0]


def test_the_typer_forgets_hands_that_left():
    need_data()
    typer = FingerTyper()
    msgs = list(iter_messages(data_file("leapjs-playback/decoded/wave.json")))[:40]
    for i, m in enumerate(msgs):
        m = _strip(m, side=True)
        if i >= 20:  # the hand left and came back: the Leap gives it a new id
            m["hands"][0]["id"] = 99
            for p in m["pointables"]:
                p["handId"] = 99
        f = parse_frame(m, typer)
        assert sorted(x.type for x in f.hands[0].fingers) == [0, 1, 2, 3, 4]
    assert set(typer._types) == {99} and set(typer._votes) == {99}
