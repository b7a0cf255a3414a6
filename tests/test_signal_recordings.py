"""The filters, the tap detector and the replay pipeline on the real Leap recordings in ../shared/data/leap."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from palmpick.hand.sources.replay import read_recording
from palmpick.signal.chain import FilterConfig
from palmpick.signal.metrics import rest_path_per_s
from palmpick.signal.series import filter_series, palm_series
from palmpick.signal.splice import splice_double_tap
from palmpick.signal.trigger import PickTrigger

try:
    from tests.conftest import run_cli
    from tests.hand_fixtures import data_file, need_data, recordings
except ImportError:  # pragma: no cover
    from conftest import run_cli
    from hand_fixtures import data_file, need_data, recordings

FINGER_TAP = "leapjs-plugins/decoded/finger-tap-54fps.json"


def decoded() -> list[str]:
    """One copy of each recording (the decoded JSON; the raw .lz hold the same frames), from the manifest."""
    return recordings("*/decoded/*.json") + recordings("jaanga-gestification/*.json")


def run_trigger(frames):
    trig = PickTrigger()
    taps, picks = [], []
    for f in frames:
        t, p = trig.update(f)
        taps += t
        picks += [p] if p else []
    return taps, picks


def test_every_recording_is_there():
    need_data()
    assert len(decoded()) == 15


@pytest.mark.parametrize("rel", decoded(), ids=lambda p: Path(p).stem)
def test_no_false_pick_on_any_real_recording(rel):
    taps, picks = run_trigger(read_recording(data_file(rel)))
    assert picks == [], [p.as_event() for p in picks]


def test_the_leaps_own_recogniser_fired_24_false_keytaps_on_them():
    need_data()
    ids = set()
    for name in ("wave", "flapping", "three-claps"):
        for f in read_recording(data_file(f"leapjs-playback/decoded/{name}.json")):
            ids |= {(name, g.get("id")) for g in f.gestures if g.get("type") == "keyTap"}
    assert len(ids) == 24
    # palmpick's palm gate finds no tap at all in the waving and flapping hands, and no pick in any of them
    for name in ("wave", "flapping", "three-claps"):
        taps, picks = run_trigger(read_recording(data_file(f"leapjs-playback/decoded/{name}.json")))
        assert picks == []
        if name != "three-claps":
            assert taps == []


def test_both_real_finger_taps_are_found():
    frames = list(read_recording(data_file(FINGER_TAP)))
    t0 = frames[0].timestamp_us
    taps, picks = run_trigger(frames)
    assert len(taps) == 2 and not picks  # ~1 s apart: two taps, not a double tap
    lows = [(t.t_low_us - t0) * 1e-6 for t in taps]
    # README: the tips dip at ~0.22-0.38 s and ~1.11-1.44 s (in the second, the index bottoms out at 1.09 s)
    assert 0.18 <= lows[0] <= 0.40 and 1.05 <= lows[1] <= 1.45
    assert all("middle" in t.fingers for t in taps)


@pytest.mark.parametrize("gap_s", [0.2, 0.3, 0.4])
def test_spliced_real_double_tap_picks_once(gap_s):
    frames = list(read_recording(data_file(FINGER_TAP)))
    spliced, low1, low2 = splice_double_tap(frames, gap_s)
    assert (low2 - low1) == pytest.approx(gap_s * 1e6, abs=1)
    taps, picks = run_trigger(spliced)
    assert len(picks) == 1
    assert 0 < picks[0].timestamp_us - low2 <= 120_000  # latency from the second lowest point
    assert "middle" in picks[0].fingers


def test_filter_on_a_real_hover_moves_less_than_the_papers():
    # jaanga leapmotion-01: the hand hovers near (10, 160, 57) from 2 to 4 s
    t, palm = palm_series(read_recording(data_file("jaanga-gestification/leapmotion-01.json")))
    rel = (t - t[0]) * 1e-6
    hover = (rel >= 2.0) & (rel <= 4.0)
    ours = rest_path_per_s(t, filter_series(t, palm, FilterConfig()), hover)
    paper = rest_path_per_s(t, filter_series(t, palm, FilterConfig(stages=("deadzone", "lwlr"))), hover)
    raw = rest_path_per_s(t, palm, hover)
    assert ours < paper < raw


def test_filter_never_jumps_on_the_real_tracking_glitches():
    # grab.json: the palm jumps 24 mm in one frame at frame 337 (confidence 0.7) and stays there
    t, palm = palm_series(read_recording(data_file("leapjs-playback/decoded/grab.json")))
    out = filter_series(t, palm, FilterConfig())
    assert np.max(np.linalg.norm(np.diff(palm, axis=0), axis=1)) > 20
    assert np.max(np.linalg.norm(np.diff(out, axis=0), axis=1)) < 12


def test_replay_json_events_and_frames():
    r = run_cli("replay", str(data_file(FINGER_TAP)), "--json", "--frames")
    assert r.returncode == 0, r.stderr
    lines = [json.loads(x) for x in r.stdout.splitlines()]
    frames = [x for x in lines if x["type"] == "frame"]
    taps = [x for x in lines if x["type"] == "tap"]
    summary = lines[-1]
    assert summary["type"] == "summary" and summary["frames"] == 89 and summary["taps"] == 2
    assert summary["picks"] == 0 and len(frames) == 89 and len(taps) == 2
    for tap in taps:
        # the fingers known when the tap was recognised (more may join it later, as in the second tap here)
        assert {"timestamp", "fingers"} <= set(tap) and tap["fingers"]
    assert "middle" in taps[0]["fingers"]
    f = frames[40]
    assert len(f["palm_raw"]) == 3 and len(f["palm_filtered"]) == 3 and len(f["joints_deg"]) == 4
    assert np.linalg.norm(np.subtract(f["palm_raw"], f["palm_filtered"])) < 10
    # every frame's joints stay inside the paper's limits
    for x in frames:
        if x["joints_deg"] is not None:
            t1, t2, t3, _ = x["joints_deg"]
            assert 0 <= t1 <= 180 and 0 <= t2 <= 180 and -150 <= t3 <= 0


def test_replay_prints_a_pick_for_a_spliced_double_tap(tmp_path, capsys):
    frames = list(read_recording(data_file(FINGER_TAP)))
    spliced, _, low2 = splice_double_tap(frames, 0.3)
    # written as a plain JSON array of v6 frames (one of the formats replay reads)
    arr = []
    for f in spliced:
        h = f.hands[0]
        arr.append(
            {
                "id": f.frame_id,
                "timestamp": f.timestamp_us,
                "hands": [
                    {
                        "id": h.id,
                        "type": h.side,
                        "palmPosition": list(h.palm_position),
                        "palmNormal": list(h.palm_normal),
                        "direction": list(h.direction),
                        "palmVelocity": list(h.palm_velocity or (0, 0, 0)),
                        "confidence": h.confidence,
                        "grabStrength": h.grab_strength,
                        "pinchStrength": h.pinch_strength,
                    }
                ],
                "pointables": [
                    {
                        "id": p.id,
                        "handId": h.id,
                        "type": p.type,
                        "tipPosition": list(p.tip_position),
                        "direction": list(p.direction or (0, 0, -1)),
                        "extended": bool(p.extended),
                    }
                    for p in h.fingers
                ],
            }
        )
    path = tmp_path / "double-tap.json"
    path.write_text(json.dumps(arr))
    from palmpick.cli import main

    assert main(["replay", str(path), "--json"]) == 0
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    picks = [x for x in lines if x["type"] == "pick"]
    assert len(picks) == 1 and "middle" in picks[0]["fingers"]
    assert 0 < picks[0]["timestamp"] - low2 <= 120_000
    assert lines[-1]["picks"] == 1


@pytest.mark.parametrize(
    "rel, gesture, expected_s",
    [
        # README: pinch > 0.8 from 0.62 to 1.67 s; grabs at 0.46-1.21 and 2.71-2.99 s; fist during 3 sweeps
        ("leapjs-playback/decoded/pinch-57fps.json", "pinch", [0.62]),
        ("leapjs-playback/decoded/grab.json", "grab", [0.46, 2.71]),
        ("leapjs-playback/decoded/confidence-demo.json", "grab", [5.13, 8.17]),
        ("leapjs-playback/decoded/test-paddle-rightwards.json", "grab", []),
    ],
)
def test_pinch_and_grab_triggers_on_real_recordings(rel, gesture, expected_s):
    from palmpick.signal.trigger import TriggerConfig

    frames = list(read_recording(data_file(rel)))
    t0 = frames[0].timestamp_us
    trig = PickTrigger(TriggerConfig(gesture=gesture))
    picks = [(p.timestamp_us - t0) * 1e-6 for f in frames for p in [trig.update(f)[1]] if p is not None]
    assert len(picks) == len(expected_s)
    for got, start in zip(picks, expected_s, strict=True):
        assert start <= got <= start + 0.3  # held for hold_s (0.15 s) after the strength crossed 0.8


def test_plot_filter_draws_fig8(tmp_path):
    import matplotlib.image as mpimg

    from palmpick.cli import main

    out = tmp_path / "fig8.png"
    assert (
        main(["plot-filter", str(data_file("jaanga-gestification/leapmotion-01.json")), "--out", str(out)])
        == 0
    )
    img = mpimg.imread(out)
    assert img.shape[0] > 500 and img.shape[1] > 800
    # three panels of curves: a good share of the pixels are not white
    assert (img[..., :3].mean(axis=2) < 0.9).mean() > 0.02
    assert main(["plot-filter", str(tmp_path / "missing.json"), "--out", str(tmp_path / "x.png")]) != 0
    assert not (tmp_path / "x.png").exists()
