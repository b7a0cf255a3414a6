"""The LeapC adapter against a stand-in `leap` module of the bindings' shape (tests/leapc_standin)."""

from __future__ import annotations

import itertools
import json
import sys
import types
from pathlib import Path

import pytest

try:  # tests/ is a package when it has __init__.py, a plain folder otherwise
    from tests.hand_fixtures import data_file
except ImportError:
    from hand_fixtures import data_file

from palmpick.errors import DeviceNotFound
from palmpick.hand.sources.leapc import LeapCSource, import_leap
from palmpick.hand.sources.replay import read_recording

STANDIN = Path(__file__).parent / "leapc_standin"


@pytest.fixture
def standin(monkeypatch):
    monkeypatch.syspath_prepend(str(STANDIN))
    monkeypatch.delitem(sys.modules, "leap", raising=False)
    import leap

    assert leap.__file__.startswith(str(STANDIN))  # the stand-in, never a real or unrelated `leap`
    leap.STANDIN_STATE.clear()
    yield leap
    sys.modules.pop("leap", None)


def test_tracking_events_become_the_same_handframes(standin):
    path = data_file("leapjs-playback/decoded/three-claps.json")
    standin.STANDIN_FRAMES[:] = json.loads(path.read_text())["frames"][:80]
    events: list[dict] = []
    src = LeapCSource(on_event=events.append)
    frames = list(itertools.islice(src, 80))
    src.close()
    truth = list(read_recording(path))[:80]
    assert [f.frame_id for f in frames] == [f.frame_id for f in truth]
    for got, want in zip(frames, truth, strict=True):
        assert got.timestamp_us == want.timestamp_us and got.interaction_box is None
        for side in ("left", "right"):
            g, w = got.hand(side), want.hand(side)
            assert g.palm_position == w.palm_position and g.palm_velocity == w.palm_velocity
            assert g.stabilized_palm_position == w.stabilized_palm_position
            assert (g.confidence, g.grab_strength, g.pinch_strength) == (
                w.confidence,
                w.grab_strength,
                w.pinch_strength,
            )
            assert [f.type for f in g.fingers] == [0, 1, 2, 3, 4]
            assert [f.tip_position for f in g.fingers] == [f.tip_position for f in w.fingers]
            assert all(f.tip_velocity is None for f in g.fingers)  # LeapC has none
            assert [f.extended for f in g.fingers] == [f.extended for f in w.fingers]
    assert standin.STANDIN_STATE["tracking_mode"] == standin.TrackingMode.Desktop
    assert standin.STANDIN_STATE["closed"] is True
    assert [e["type"] for e in events[:2]] == ["connected", "deviceEvent"]


def test_leapc_frames_can_be_recorded_and_replayed(standin, tmp_path):
    from palmpick.hand.recording import JsonlRecorder

    standin.STANDIN_FRAMES[:] = json.loads(data_file("leapjs-playback/decoded/grab.json").read_text())[
        "frames"
    ][:30]
    out = tmp_path / "c.jsonl"
    with JsonlRecorder(out) as rec:
        src = LeapCSource(on_message=rec.write)
        live = list(itertools.islice(src, 30))
        src.close()
    assert list(read_recording(out)) == live


def test_a_bad_tracking_event_is_dropped_and_counted(standin):
    frames = json.loads(data_file("leapjs-playback/decoded/wave.json").read_text())["frames"][:6]
    frames[2] = json.loads(json.dumps(frames[2]))
    frames[2]["hands"][0]["palmPosition"] = [float("nan"), 0.0, 0.0]
    standin.STANDIN_FRAMES[:] = frames
    src = LeapCSource()
    got = list(itertools.islice(src, 5))
    src.close()
    assert [f.frame_id for f in got] == [frames[i]["id"] for i in (0, 1, 3, 4, 5)]
    assert src.stats.reasons == {"non_finite": 1}


def test_no_service_is_device_not_found(standin):
    standin.STANDIN_STATE["no_service"] = True
    with pytest.raises(DeviceNotFound, match="no Ultraleap tracking service"):
        next(iter(LeapCSource()))


def test_missing_bindings_name_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "leap", None)  # import leap -> ImportError
    with pytest.raises(DeviceNotFound, match="leapc-python-bindings"):
        import_leap()


def test_an_unrelated_leap_package_is_refused(monkeypatch):
    monkeypatch.setitem(sys.modules, "leap", types.ModuleType("leap"))  # PyPI's `leap`: no Connection
    with pytest.raises(
        DeviceNotFound, match=r"not Ultraleap's bindings \(no leap.Connection, leap.Listener\)"
    ):
        LeapCSource()


def test_palmpick_record_hand_leapc(standin, tmp_path, capsys):
    from palmpick.cli import main

    standin.STANDIN_FRAMES[:] = json.loads(data_file("leapjs-playback/decoded/wave.json").read_text())[
        "frames"
    ]
    out = tmp_path / "r.jsonl"
    assert main(["record", "--hand", "leapc", "--out", str(out), "--frames", "50"]) == 0
    summary = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert summary["hand"] == "leapc" and summary["frames"] >= 50 and summary["dropped"] == 0
    lines = out.read_text().splitlines()
    assert json.loads(lines[0]) == {"version": 6, "serviceVersion": "leapc"}
    assert len(list(read_recording(out))) == summary["frames"]


def test_palmpick_record_hand_leapc_without_bindings(monkeypatch, tmp_path, capsys):
    from palmpick.cli import main

    monkeypatch.setitem(sys.modules, "leap", None)
    assert main(["record", "--hand", "leapc", "--out", str(tmp_path / "x.jsonl")]) == 1
    assert "leapc-python-bindings" in capsys.readouterr().err
