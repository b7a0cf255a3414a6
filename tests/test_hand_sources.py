"""Every hand source is a HandSource (the typing.Protocol): iterable, counted, closable."""

from __future__ import annotations

import itertools
import sys
from pathlib import Path

import pytest

try:  # tests/ is a package when it has __init__.py, a plain folder otherwise
    from tests.hand_fixtures import data_file
except ImportError:
    from hand_fixtures import data_file

from palmpick.hand.frame import HandFrame
from palmpick.hand.sources.base import HandSource
from palmpick.hand.sources.leap_ws import LeapWebSocketSource
from palmpick.hand.sources.replay import ReplaySource
from palmpick.hand.sources.synthetic import SyntheticSource


def test_the_sources_satisfy_the_protocol(monkeypatch):
    monkeypatch.syspath_prepend(str(Path(__file__).parent / "leapc_standin"))
    monkeypatch.delitem(sys.modules, "leap", raising=False)
    from palmpick.hand.sources.leapc import LeapCSource

    sources = [
        LeapWebSocketSource("ws://127.0.0.1:9"),
        LeapCSource(),
        ReplaySource(data_file("leapjs-playback/decoded/wave.json")),
        SyntheticSource(seed=1, targets=1, speed=0),
    ]
    assert all(isinstance(s, HandSource) for s in sources)  # the protocol's names are there...
    sys.modules.pop("leap", None)
    # ...and they behave: the two that need no device hand out HandFrames, count them, and stop on close
    for src in sources[2:]:
        it = iter(src)
        frames = list(itertools.islice(it, 10))
        if src is sources[2]:  # closed while iterating: the rest of the recording never comes
            src.close()
            assert list(it) == []
        assert len(frames) == 10 and all(isinstance(f, HandFrame) for f in frames)
        assert all(b.timestamp_us > a.timestamp_us for a, b in zip(frames, frames[1:], strict=False))
        assert src.stats.frames >= 10 and src.stats.dropped == 0
        src.close()
        assert list(src) == []


def test_synthetic_source_counts_and_stops():
    src = SyntheticSource(seed=2, targets=1, speed=0)
    frames = list(itertools.islice(src, 50))
    assert len(frames) == 50 and src.stats.frames == 50 and src.stats.dropped == 0
    # device time goes forward, one scripted sample per frame: nothing was dropped or reordered on the way
    # through the Leap JSON and the intake (the palm survives that round trip to the JSON's precision)
    ts = [f.timestamp_us for f in frames]
    assert all(b > a for a, b in zip(ts, ts[1:], strict=False))
    for got, scripted in zip(frames, src.frames[:50], strict=True):
        assert got.timestamp_us == scripted.timestamp_us
        assert got.hands[0].palm_position == pytest.approx(scripted.hands[0].palm_position, abs=1e-3)
    src.close()
    assert list(src) == []


def test_replay_source_of_a_missing_file_is_an_error(tmp_path):
    from palmpick.hand.sources.formats import RecordingError

    with pytest.raises(RecordingError):
        ReplaySource(tmp_path / "none.json")
