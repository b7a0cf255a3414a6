"""The tracker's frame rate and the detector's rejected frames: counted, shown in the hand panel, and summed
in the session report, from the real double tap of finger-tap-54fps with whole-hand jumps in it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from palmpick.hmi.readouts import hand_monitor
from palmpick.record.mcap_reader import Event, Session
from palmpick.record.table4 import format_table, table4
from palmpick.signal.trigger import PickTrigger

try:
    from tests.test_signal_artifacts import moved, spliced, tap_frames
except ImportError:  # pragma: no cover
    from test_signal_artifacts import moved, spliced, tap_frames


def jumped_double_tap(jumps: int = 3):
    frames, low1, low2 = spliced()
    idx = tap_frames(frames, low1, low2)
    out = list(frames)
    for i in idx[2 : 2 + 8 * jumps : 8]:
        out[i] = moved(frames[i], palm=(22.0, 0.0, 0.0), tips=(22.0, 0.0, 0.0))
    return out


def test_tracker_stats_count_the_rejected_frames_and_the_frame_rate():
    trig = PickTrigger()
    stats = []
    for f in jumped_double_tap(3):
        trig.update(f)
        stats.append(trig.tracker_stats())
    assert stats[-1]["rejected"] == 3
    # finger-tap-54fps: 18.1 ms frames with a few dropped ones
    assert 45.0 <= stats[-1]["tracker_hz"] <= 56.0
    assert max(s["rejected_per_s"] for s in stats) >= 1.0
    assert stats[0]["rejected_per_s"] == 0.0


def test_the_hand_panel_shows_them():
    trig = PickTrigger()
    for f in jumped_double_tap(2):
        trig.update(f)
    md = hand_monitor({"palm": [0.0, 200.0, 0.0], "fingers": []}, None, trig.tracker_stats())
    assert "**Tracker**: " in md and "fps" in md and "rejected" in md and "(2 in all)" in md
    assert "**Tracker**" not in hand_monitor({"palm": [0.0, 200.0, 0.0], "fingers": []})


def test_the_session_report_counts_them():
    trig = PickTrigger()
    events = []
    frames = jumped_double_tap(3)
    for f in frames:
        trig.update(f)
        events.append(Event("hand/raw", f.timestamp_us, 0, {"palm": [0, 0, 0]} | trig.tracker_stats()))
    # the operator switched the gesture and back: a new detector counts from 0 again
    trig2 = PickTrigger()
    t0 = frames[-1].timestamp_us + 1_000_000
    for k, f in enumerate(jumped_double_tap(2)):
        trig2.update(type(f)(timestamp_us=t0 + k * 18_000, frame_id=f.frame_id, hands=f.hands))
        events.append(Event("hand/raw", t0 + k * 18_000, 0, {"palm": [0, 0, 0]} | trig2.tracker_stats()))
    t = table4(Session(Path("x.mcap"), events=events, complete=True))
    assert t.rejected == 5
    assert 45.0 <= t.tracker_hz <= 56.0
    assert "rejected by the tap detector: 5" in format_table(t)
    assert np.isfinite(t.as_dict()["tracker_hz"])
