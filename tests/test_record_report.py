"""`palmpick report`: Table 4 computed from a recorded session's events, and its plots."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from palmpick.control.events import EventBus
from palmpick.record.mcap_reader import read_session
from palmpick.record.mcap_writer import SessionRecorder
from palmpick.record.table4 import table4

S = 1_000_000  # device microseconds per second


def cli(*args: str) -> tuple[int, str]:
    """palmpick ARGS in this process: (exit code, stdout)."""
    import contextlib
    import io

    from palmpick.cli import main

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(list(args))
    return rc, buf.getvalue()


def _session(path: Path) -> None:
    """Two picks published on a bus as the loop publishes them, with known timings:
    fruit 1: ready reached at 1 s, acks of 70 and 80 ms, a double tap of 332 ms, trigger at 9.332 s, done at 15 s;
    a trigger at 19 s refused by the safety layer;
    fruit 2 (targeting from 15.5 s, when ready is reached again): acks of 60 ms, taps at 20.0 and 20.3 s,
    trigger 20.35 s, aborted at 22 s;
    fruit 3: taps at 30 and 30.25 s, trigger 30.3 s, the session ends before its result."""
    bus = EventBus()
    with SessionRecorder(path) as rec:
        rec.attach(bus)
        bus.publish(
            "mode", 0, {"mode": "ready", "collaborative": True}
        )  # LoopControl's change: no frame time
        bus.publish("mode", 1 * S, {"mode": "ready", "tracking": True, "collaborative": True})
        for t, palm in [(2 * S, [0, 200, 0]), (3 * S, [10, 210, -5])]:
            bus.publish("hand/raw", t, {"palm": palm, "side": "right"})
            bus.publish("hand/filtered", t, {"palm": palm})
        bus.publish("joints/command", 2 * S, {"joints_deg": [90, 90, -40, 0], "speed_deg_s": 60})
        bus.publish("joints/state", 2 * S + 70_000, {"joints_deg": [90, 90, -40, 0], "response_ms": 70.0})
        bus.publish("joints/state", 3 * S + 80_000, {"joints_deg": [80, 95, -45, 0], "response_ms": 80.0})
        bus.publish("tap", 9 * S + 100_000, {"fingers": [1], "onset_us": 9 * S})
        bus.publish("tap", 9 * S + 300_000, {"fingers": [1], "onset_us": 9 * S + 200_000})
        bus.publish(
            "pick",
            9 * S + 332_000,
            {"trigger": {"gesture_ms": 332.0, "fingers": ["index"]}, "accepted": True},
        )
        # acks during the pick sequence belong to no fruit's targeting
        bus.publish("joints/state", 10 * S, {"joints_deg": [80, 95, -45, 0], "response_ms": 500.0})
        bus.publish("pick", 15 * S, {"result": "done", "fruit_held": True})
        bus.publish("mode", 15 * S, {"mode": "ready", "collaborative": True})
        bus.publish("mode", 15 * S + 500_000, {"mode": "ready", "tracking": True, "collaborative": True})
        bus.publish("joints/state", 16 * S, {"joints_deg": [80, 95, -45, 0], "response_s": 0.060})
        bus.publish("tap", 20 * S + 50_000, {"fingers": [1], "onset_us": 20 * S})
        bus.publish("tap", 20 * S + 320_000, {"fingers": [1], "onset_us": 20 * S + 300_000})
        bus.publish(
            "pick", 19 * S, {"trigger": {"gesture_ms": 310.0}, "accepted": False, "reason": "keepout"}
        )
        bus.publish("pick", 20 * S + 350_000, {"phase": "trigger"})
        bus.publish("pick", 22 * S, {"result": "aborted"})
        bus.publish("tap", 30 * S + 10_000, {"fingers": [1], "onset_us": 30 * S})
        bus.publish("tap", 30 * S + 260_000, {"fingers": [1], "onset_us": 30 * S + 250_000})
        bus.publish("pick", 30 * S + 300_000, {"phase": "trigger"})


def test_table4_rows_follow_from_the_events(tmp_path: Path) -> None:
    _session(tmp_path / "s.mcap")
    t = table4(read_session(tmp_path / "s.mcap"))
    assert len(t.rows) == 4
    r1, refused, r2, r3 = t.rows
    assert (
        refused.picked is False and refused.refusal == "keepout" and refused.targeting_s == pytest.approx(3.5)
    )
    assert r1.targeting_s == pytest.approx(8.332) and r1.double_tap_ms == pytest.approx(332.0)
    assert r1.response_ms == pytest.approx(75.0) and r1.acks == 2 and r1.picked is True
    # fruit 2's targeting starts when the arm is back at ready after fruit 1 (15.5 s); the refusal does not reset it
    assert r2.targeting_s == pytest.approx(4.85) and r2.double_tap_ms == pytest.approx(350.0)
    assert r2.response_ms == pytest.approx(60.0) and r2.picked is False
    # fruit 3's targeting runs from fruit 2's end at 22 s (no ready event in between)
    assert r3.targeting_s == pytest.approx(8.3) and r3.picked is None and r3.response_ms is None
    assert t.picks_done == 1 and t.picks_aborted == 1 and t.picks_refused == 1
    assert t.averages["double_tap_ms"] == pytest.approx((332 + 310 + 350 + 300) / 4)
    assert t.averages["response_ms"] == pytest.approx((75 + 60 + 60) / 3)  # the refused row had the 60 ms ack
    assert t.session_s == pytest.approx(29.3)


def test_report_command_prints_table_and_draws_plots(tmp_path: Path) -> None:
    _session(tmp_path / "s.mcap")
    rc, text = cli("report", str(tmp_path / "s.mcap"), "--json", "--plots", str(tmp_path))
    out = text.strip().splitlines()
    assert rc == 0
    assert len(out) == 1
    rep = json.loads(out[0])
    assert [p["picked"] for p in rep["picks"]] == [True, False, False, None]
    assert rep["picks"][0]["double_tap_ms"] == pytest.approx(332.0)
    assert rep["paper_averages"] == {"response_ms": 74.4, "double_tap_ms": 332.0, "targeting_s": 8.3}
    for name in ("palm.png", "joints.png", "targeting.png"):
        png = tmp_path / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    rc, text = cli("report", str(tmp_path / "s.mcap"))
    assert rc == 0
    assert "   1           75.0              332            8.3  yes" in text
    assert "picks: 4 triggered, 1 done, 1 aborted, 1 refused" in text


def test_report_of_a_non_mcap_file_fails_cleanly(tmp_path: Path) -> None:
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"hello")
    r = subprocess.run(
        [sys.executable, "-m", "palmpick.cli", "report", str(bad)], capture_output=True, text=True
    )
    assert r.returncode == 1 and "not an MCAP file" in r.stderr and r.stdout == ""


def test_response_time_from_the_link_lines(tmp_path: Path) -> None:
    """A "c" motion line and its "A <seq>" reply, timed on the host's clock (the recorder's log time)."""
    clock = [0]
    path = tmp_path / "link.mcap"
    with SessionRecorder(path, wall_clock_ns=lambda: clock[0]) as rec:
        rec("mode", 1 * S, {"mode": "ready", "tracking": True})
        for k, (sent_ms, reply_ms) in enumerate([(1000, 1074), (1100, 1176), (1200, 1273)]):
            clock[0] = sent_ms * 1_000_000
            rec("serial/tx", 1 * S + k, {"line": f"c {100 + k} 0 0 -50 0 6000*ABCD"})
            rec("serial/tx", 1 * S + k, {"line": f"s {200 + k}*ABCD"})  # a status poll: not a motion command
            clock[0] = reply_ms * 1_000_000
            rec("serial/rx", 1 * S + k, {"line": f"A {100 + k} idle 10 0 0 0 0 00 00 00 00*AE86"})
        rec("pick", 2 * S, {"trigger": {"gesture_ms": 330.0}, "accepted": True})
    (row,) = table4(read_session(path)).rows
    assert row.acks == 3 and row.response_ms == pytest.approx((74 + 76 + 73) / 3)
