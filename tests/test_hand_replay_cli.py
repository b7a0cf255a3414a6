"""`palmpick replay FILE --json [--frames]`: its output (docs/architecture.md, "What the commands print"), checked on real recordings."""

from __future__ import annotations

import csv
import json

import pytest

try:  # tests/ is a package when it has __init__.py, a plain folder otherwise
    from tests.hand_fixtures import data_file
except ImportError:
    from hand_fixtures import data_file

from palmpick.cli import main
from palmpick.hand.frame import Hand, HandFrame
from palmpick.hand.steering import steering_hand


def _run(capsys, *args: str) -> list[dict]:
    assert main(["replay", *args]) == 0
    return [json.loads(line) for line in capsys.readouterr().out.splitlines()]


def test_summary_line_only_without_frames(capsys):
    out = _run(capsys, str(data_file("leapjs-playback/raw/wave.json.lz")), "--json")
    assert out[-1]["type"] == "summary"
    assert {k: out[-1][k] for k in ("frames", "dropped", "hand_side")} == {
        "frames": 111,
        "dropped": 0,
        "hand_side": "right",
    }
    # a waving hand taps nothing (the Leap's own recogniser saw keyTaps in it: test_signal_recordings.py)
    assert out[-1]["taps"] == 0 and out[-1]["picks"] == 0
    assert all(r["type"] != "frame" for r in out)


@pytest.mark.parametrize("side", ["right", "left"])
def test_two_hands_the_configured_side_steers(capsys, side):
    path = data_file("leapjs-playback/decoded/three-claps.json")
    out = _run(capsys, str(path), "--json", "--frames", "--hand-side", side)
    frames = [r for r in out if r["type"] == "frame"]
    assert len(frames) == 403 and out[-1]["hand_side"] == side
    rows = csv.DictReader((path.parent.parent / "derived/three-claps.palm.csv").open())
    want = {
        int(r["frame_id"]): [float(r[f"palm_{a}"]) for a in "xyz"] for r in rows if r["hand_type"] == side
    }
    for r in frames:
        assert r["hand"]["side"] == side and r["hand"]["rule"] == "side"
        assert r["palm_raw"] == pytest.approx(want[r["frame_id"]])
        assert set(r) >= {"timestamp", "palm_raw", "palm_filtered", "target_m", "joints_deg"}


def test_bad_lines_are_dropped_and_counted_and_a_handless_frame_has_nulls(capsys, tmp_path):
    good = json.loads(data_file("leapjs-playback/decoded/grab.json").read_text())["frames"][:5]
    empty = {
        "id": good[-1]["id"] + 1,
        "timestamp": good[-1]["timestamp"] + 9000,
        "hands": [],
        "pointables": [],
    }
    lines = [json.dumps({"version": 6})] + [json.dumps(f) for f in good]
    lines.insert(3, '{"id": 1, "timestamp": 2, "hands": [{"id": 1, "palmPosition": [1e9, 0, 0]}]}')
    lines.insert(4, "garbage")
    lines.append(json.dumps(empty))
    p = tmp_path / "r.jsonl"
    p.write_text("\n".join(lines))
    out = _run(capsys, str(p), "--json", "--frames")
    assert out[-1]["frames"] == 6 and out[-1]["dropped"] == 2
    assert out[-1]["drop_reasons"] == {"absurd": 1, "json": 1}
    last = [r for r in out if r["type"] == "frame"][-1]
    assert last["hand"] is None and last["palm_raw"] is None and last["timestamp"] == empty["timestamp"]


def test_a_missing_file_is_a_clear_error(capsys, tmp_path):
    assert main(["replay", str(tmp_path / "nope.jsonl")]) == 1
    assert "no such recording" in capsys.readouterr().err


def _hand(hid: int, side, x: float) -> Hand:
    return Hand(hid, side, None, (x, 200.0, 0.0), None, None, None, None, None)


def test_steering_rules():
    one_left = HandFrame(1, 1, (_hand(1, "left", 0.0),))
    assert steering_hand(one_left, "right") == (one_left.hands[0], "only")
    v1_two = HandFrame(1, 1, (_hand(1, None, 50.0), _hand(2, None, -50.0)))
    assert steering_hand(v1_two, "right")[0].id == 1 and steering_hand(v1_two, "left")[0].id == 2
    assert steering_hand(v1_two, "left")[1] == "x_order"
    two_left = HandFrame(1, 1, (_hand(1, "left", 0.0), _hand(2, "left", 9.0)))
    assert steering_hand(two_left, "right") == (None, "none")
    assert steering_hand(HandFrame(1, 1), "right") == (None, "none")


def test_the_config_chooses_the_steering_hand(capsys, tmp_path):
    import importlib.resources

    body = importlib.resources.files("palmpick.configs").joinpath("paper.toml").read_text()
    cfg = tmp_path / "robot.toml"
    cfg.write_text(body + '\n[hand]\nsteering_side = "left"\n')
    out = _run(
        capsys, str(data_file("leapjs-playback/decoded/three-claps.json")), "--config", str(cfg), "--frames"
    )
    assert out[-1]["hand_side"] == "left"
    assert {r["hand"]["side"] for r in out if r["type"] == "frame"} == {"left"}
    cfg.write_text(body + '\n[hand]\nsteering_side = "middle"\n')
    assert main(["replay", str(data_file("leapjs-playback/decoded/wave.json")), "--config", str(cfg)]) == 1
    assert "hand.steering_side" in capsys.readouterr().err
