"""Raw frames in a session: recorded as Leap v6 JSON, replayed by `palmpick replay SESSION.mcap` exactly as
the original recording replays."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from palmpick.hand.sources.replay import read_recording
from palmpick.hmi.drag_hand import DraggedHand
from palmpick.record.leap_json import FRAME_TOPIC, RecordedSource
from palmpick.record.mcap_reader import read_session
from palmpick.record.mcap_writer import SessionRecorder
from tests.hand_fixtures import data_file


def cli(*args: str) -> list[str]:
    """Run a palmpick command in this process (as `palmpick ARGS`); its stdout lines."""
    import contextlib
    import io

    from palmpick.cli import main

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(list(args))
    assert rc == 0, f"palmpick {' '.join(args)} exited {rc}"
    return buf.getvalue().splitlines()


def _replay(path: Path) -> list[dict]:
    return [json.loads(line) for line in cli("replay", str(path), "--json", "--frames")]


@pytest.mark.parametrize(
    "name", ["leapjs-plugins/decoded/finger-tap-110fps.json", "jaanga-gestification/leapmotion-03.json"]
)
def test_recorded_session_replays_like_the_recording(tmp_path: Path, name: str) -> None:
    src = data_file(name)
    session = tmp_path / "s.mcap"
    with SessionRecorder(session) as rec:
        n = sum(1 for _ in RecordedSource(read_recording(src), rec))
    assert len(read_session(session).topic(FRAME_TOPIC)) == n > 50
    original, replayed = _replay(src), _replay(session)
    assert replayed == original  # every frame's palm, filtered palm, target, joints; taps; summary
    assert original[-1]["type"] == "summary" and original[-1]["frames"] == n


def test_dragged_hand_double_tap_recorded_replays_as_a_pick(tmp_path: Path) -> None:
    now = [0.0]
    hand = DraggedHand(rate_hz=60, clock=lambda: now[0])
    frames = []
    for i in range(240):
        now[0] = i / 60
        if i == 60:
            assert hand.double_tap()
        frames.append(hand.frame_at(now[0]))
    session = tmp_path / "s.mcap"
    with SessionRecorder(session) as rec:
        list(RecordedSource(frames, rec))
    summary = _replay(session)[-1]
    assert summary["frames"] == 240 and summary["taps"] == 2 and summary["picks"] == 1


def test_session_without_raw_frames_replays_the_palm(tmp_path: Path) -> None:
    session = tmp_path / "s.mcap"
    with SessionRecorder(session) as rec:
        for i in range(30):
            rec(
                "hand/raw",
                1000 + i * 16_000,
                {"palm": [i * 1.0, 200.0, 0.0], "side": "right", "confidence": 1.0},
            )
    lines = _replay(session)
    frames = [line for line in lines if line["type"] == "frame"]
    assert len(frames) == 30 and frames[5]["palm_raw"] == [5.0, 200.0, 0.0]
