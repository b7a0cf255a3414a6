"""Session recording to MCAP: round trip, bad input, Foxglove-readable layout, crash safety (SIGKILL)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from mcap.reader import make_reader

from palmpick.control.events import TOPICS, EventBus
from palmpick.errors import ConfigError
from palmpick.record.mcap_reader import SessionFileError, read_session
from palmpick.record.mcap_writer import RecordSettings, SessionRecorder
from tests._wait import until


def _config():
    from palmpick.config import load_config

    return load_config()


def test_every_topic_round_trips_with_device_timestamps(tmp_path: Path) -> None:
    cfg = _config()
    path = tmp_path / "s.mcap"
    bus = EventBus()
    with SessionRecorder(path, cfg) as rec:
        rec.attach(bus)
        for i, topic in enumerate(TOPICS):
            bus.publish(topic, 1_000_000 + i, {"i": i, "joints_deg": [90.0, 45.5, -30.25, 1e-9]})
    s = read_session(path)
    assert s.complete
    assert [e.topic for e in s.events] == list(TOPICS)
    assert [e.timestamp_us for e in s.events] == [1_000_000 + i for i in range(len(TOPICS))]
    assert s.events[3].payload == {"i": 3, "joints_deg": [90.0, 45.5, -30.25, 1e-9]}
    # the robot config and its hash travel with the session
    assert s.config_hash == cfg.hash and len(s.config_hash) == 64
    assert s.config_raw == json.loads(json.dumps(cfg.raw))


def test_file_is_standard_mcap_with_json_schemas(tmp_path: Path) -> None:
    """What Foxglove needs: an indexed MCAP, JSON messages, a jsonschema per channel, device time."""
    path = tmp_path / "s.mcap"
    with SessionRecorder(path, _config()) as rec:
        rec("joints/command", 2_000_000, {"joints_deg": [90, 90, 0, 0], "speed_deg_s": 60})
        rec("tap", 2_100_000, {"fingers": [1]})
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == 3  # + session/config
        channels = {c.topic: c for c in summary.channels.values()}
        assert channels["joints/command"].message_encoding == "json"
        schema = summary.schemas[channels["joints/command"].schema_id]
        assert schema.encoding == "jsonschema"
        assert json.loads(schema.data)["properties"]["joints_deg"]["maxItems"] == 4
        msgs = [(ch.topic, m.publish_time) for _, ch, m in reader.iter_messages(topics=["tap"])]
        assert msgs == [("tap", 2_100_000_000)]
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        assert "robot_hash" in meta["palmpick/session"]


def test_bad_events_are_dropped_and_counted_not_recorded(tmp_path: Path) -> None:
    path = tmp_path / "s.mcap"
    with SessionRecorder(path) as rec:
        rec("target", -5, {"target_m": [0, 0.3, 0.1]})  # negative device time
        rec("target", 1.5, {"target_m": [0, 0.3, 0.1]})  # not an int
        rec("target", 10, ["not", "a", "dict"])  # type: ignore[arg-type]
        rec("target", 11, {"obj": object()})  # not JSON-able
        rec("target", 12, {"target_m": [float("nan"), 0.3, 0.1]})  # NaN -> null, recorded
    assert rec.dropped == 4 and rec.messages == 1
    s = read_session(path)
    assert [(e.timestamp_us, e.payload) for e in s.events] == [(12, {"target_m": [None, 0.3, 0.1]})]


def test_settings_are_validated_and_name_the_field() -> None:
    with pytest.raises(ConfigError, match="record.flush_period_s"):
        RecordSettings(flush_period_s=2.0)
    with pytest.raises(ConfigError, match="record.chunk_size"):
        RecordSettings(chunk_size=10)


def test_not_an_mcap_file_is_a_clear_error(tmp_path: Path) -> None:
    p = tmp_path / "x.mcap"
    p.write_text('{"version": 6}\n')
    with pytest.raises(SessionFileError, match="not an MCAP"):
        read_session(p)
    with pytest.raises(SessionFileError, match="no such file"):
        read_session(tmp_path / "missing.mcap")


def test_a_file_cut_anywhere_reads_up_to_the_cut(tmp_path: Path) -> None:
    path = tmp_path / "s.mcap"
    with SessionRecorder(path) as rec:
        for i in range(300):
            rec("joints/state", i, {"i": i})
            if i % 50 == 49:
                rec.flush()
    data = path.read_bytes()
    counts = []
    cuts = [*range(8, len(data), max(1, len(data) // 50)), len(data) - 4, len(data) - 1]  # + in the end magic
    for cut in cuts:
        (tmp_path / "cut.mcap").write_bytes(data[:cut])
        s = read_session(tmp_path / "cut.mcap")
        assert not s.complete
        assert [e.payload["i"] for e in s.events] == list(range(len(s.events)))  # a prefix, no garbage
        counts.append(len(s.events))
    assert counts == sorted(counts) and counts[-1] == 300 and 0 < counts[len(counts) // 2] < 300


def wait_until(pred, what: str, timeout: float = 60.0):
    got = until(pred, timeout, 0.05)
    assert got, f"no {what} within {timeout} s"
    return got


_CHILD = textwrap.dedent(
    """
    import sys, time
    from palmpick.record.mcap_writer import RecordSettings, SessionRecorder
    rec = SessionRecorder(sys.argv[1], settings=RecordSettings(flush_period_s=0.5))
    i = 0
    while True:
        rec("joints/command", 1000 * i, {"i": i, "wall": time.time()})
        i += 1
        if i == 10:
            print("recording", flush=True)
        time.sleep(0.005)
    """
)


def _on_disk(path: Path, tmp_path: Path) -> int:
    """How many events a reader finds in the file as it is on disk now (a copy: the writer goes on)."""
    snap = tmp_path / "snapshot.mcap"
    snap.write_bytes(path.read_bytes())
    return len(read_session(snap).events)


def test_sigkill_loses_only_what_the_flusher_had_not_written(tmp_path: Path) -> None:
    """The order of events: the child records and never calls flush; its flusher thread puts the events on
    disk (a reader sees them while the child runs); the child is killed mid-chunk; what was on disk before
    the kill is all there, a clean prefix. How much a crash loses is the flush period
    (RecordSettings.flush_period_s, 0.5 s here), the flusher's timer, not this test's."""
    path = tmp_path / "killed.mcap"
    child = subprocess.Popen([sys.executable, "-c", _CHILD, str(path)], stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout is not None and child.stdout.readline().strip() == "recording"
        # two flushes seen from outside: the second proves the flusher goes on by itself
        first = wait_until(lambda: _on_disk(path, tmp_path) or None, "a first flush")
        on_disk = wait_until(lambda: (n := _on_disk(path, tmp_path)) > first and n, "a second flush")
        os.kill(child.pid, signal.SIGKILL)  # the child writes on between flushes: the kill lands mid-chunk
        child.wait(timeout=10)
    finally:
        if child.poll() is None:
            child.kill()
    assert child.returncode == -signal.SIGKILL
    s = read_session(path)
    assert not s.complete
    idx = [e.payload["i"] for e in s.events]
    assert idx == list(range(len(idx))), "not a clean prefix"
    assert len(idx) >= on_disk > first > 0, (len(idx), on_disk, first)  # nothing flushed was lost
