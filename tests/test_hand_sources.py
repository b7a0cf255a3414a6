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
    assert all(isinstance(s, HandSource) for s in sources)
    sys.modules.pop("leap", None)


def test_synthetic_source_counts_and_stops():
    src = SyntheticSource(seed=2, targets=1, speed=0)
    frames = list(itertools.islice(src, 50))
    assert len(frames) == 50 and src.stats.frames == 50 and src.stats.dropped == 0
    assert [f.timestamp_us for f in frames] == [f.timestamp_us for f in src.frames[:50]]
    src.close()
    assert list(src) == []


def test_replay_source_of_a_missing_file_is_an_error(tmp_path):
    from palmpick.hand.sources.formats import RecordingError

    with pytest.raises(RecordingError):
        ReplaySource(tmp_path / "none.json")
