"""Property: random and mutated frames are dropped and counted, never crash, and never get through broken."""

from __future__ import annotations

import copy
import json
import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

try:  # tests/ is a package when it has __init__.py, a plain folder otherwise
    from tests.hand_fixtures import data_file, leap_data_present, need_data
except ImportError:
    from hand_fixtures import data_file, leap_data_present, need_data

from palmpick.hand.frame import HandFrame
from palmpick.hand.intake import FrameIntake
from palmpick.hand.parse import MAX_POSITION_MM
from palmpick.hand.sources.formats import iter_messages
from palmpick.hand.sources.leap_ws import LeapWebSocketSource

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

json_leaf = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**63), max_value=2**63),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
)
json_value = st.recursive(
    json_leaf,
    lambda kids: st.lists(kids, max_size=5) | st.dictionaries(st.text(max_size=12), kids, max_size=6),
    max_leaves=30,
)
nasty = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, 1e300, -1e9, 2e3, "", "12", None, True, [], {}, [1, 2]]),
    json_leaf,
)


def _real_frames() -> list[dict]:
    if not leap_data_present():  # the tests that use them say why (need_data)
        return []
    out = []
    for rel in (
        "leapjs-playback/decoded/three-claps.json",
        "jaanga-gestification/leapmotion-02.json",
        "leapjs-plugins/decoded/finger-tap-54fps.json",
    ):
        msgs = [m for m in iter_messages(data_file(rel)) if isinstance(m, dict)]
        out += msgs[:: max(1, len(msgs) // 15)]
    return out


REAL = _real_frames()


def _paths(obj, prefix=()):
    yield prefix
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _paths(v, (*prefix, i))


def _check_good(frame: HandFrame) -> None:
    """What every frame that gets through must satisfy."""
    assert isinstance(frame.timestamp_us, int) and frame.timestamp_us >= 0
    ids = [h.id for h in frame.hands]
    assert len(set(ids)) == len(ids)
    for h in frame.hands:
        assert all(math.isfinite(v) and abs(v) <= MAX_POSITION_MM for v in h.palm_position)
        for vec in (h.palm_velocity, h.palm_normal, h.direction, h.stabilized_palm_position):
            assert vec is None or all(math.isfinite(v) for v in vec)
        for s in (h.confidence, h.grab_strength, h.pinch_strength):
            assert s is None or 0.0 <= s <= 1.0
        types = [f.type for f in h.fingers if f.type >= 0]
        assert len(set(types)) == len(types) and all(0 <= t <= 4 for t in types)
        for f in h.fingers:
            assert all(math.isfinite(v) and abs(v) <= MAX_POSITION_MM for v in f.tip_position)
    for g in frame.gestures:
        for key in ("position", "startPosition", "center", "direction", "normal"):
            if key in g:
                assert all(math.isfinite(v) for v in g[key])


@SETTINGS
@given(st.lists(json_value, max_size=12))
def test_random_json_is_counted_and_never_crashes(values):
    intake = FrameIntake()
    for v in values:
        frame = intake.accept(v)
        if frame is not None:
            _check_good(frame)
    s = intake.stats
    assert s.frames + s.dropped + s.other == len(values)
    assert s.dropped == sum(s.reasons.values())


@SETTINGS
@given(st.data())
def test_mutated_real_frames_are_dropped_or_still_valid(data):
    need_data()
    frame = copy.deepcopy(data.draw(st.sampled_from(REAL)))
    for _ in range(data.draw(st.integers(1, 4))):
        paths = [p for p in _paths(frame) if p]
        if not paths:
            break
        path = data.draw(st.sampled_from(paths))
        node = frame
        for k in path[:-1]:
            node = node[k]
        if data.draw(st.booleans()):
            # a copy: the next mutation may land inside it, and hypothesis hands the same object out again
            node[path[-1]] = copy.deepcopy(data.draw(nasty))
        elif isinstance(node, dict):
            del node[path[-1]]
        else:
            node.pop(path[-1])
    intake = FrameIntake()
    out = intake.accept(frame)
    if out is None:
        assert intake.stats.dropped + intake.stats.other == 1
    else:
        _check_good(out)
        assert intake.stats.frames == 1


@SETTINGS
@given(st.lists(st.text(max_size=60) | json_value.map(json.dumps), max_size=10))
def test_random_wire_messages_never_crash_the_source(messages):
    src = LeapWebSocketSource("ws://127.0.0.1:1")  # never connected: _handle is what the socket loop calls
    for m in messages:
        frame = src._handle(m)
        if frame is not None:
            _check_good(frame)
    s = src.stats
    assert s.frames + s.dropped + s.other == len(messages)


@SETTINGS
@given(st.lists(st.binary(max_size=80), max_size=8))
def test_garbage_jsonl_files_replay_to_counts(tmp_path_factory, lines):
    from palmpick.hand.sources.replay import FrameStats, read_recording

    p = tmp_path_factory.mktemp("fuzz") / "g.jsonl"
    p.write_bytes(b"\n".join(lines))
    stats = FrameStats()
    for f in read_recording(p, stats):
        _check_good(f)
    assert stats.dropped == sum(stats.reasons.values())


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.lists(
        st.one_of(
            st.text(max_size=40), json_value.map(json.dumps), json_value, st.sampled_from(REAL or [{}])
        ),
        max_size=8,
    ),
    st.sampled_from(["v1", "v2", "v3", "v4", "ultraleap"]),
)
def test_garbage_over_the_real_wire_never_crashes_service_or_source(items, profile):
    from palmpick.hand.fake_leap import FakeLeapService, running

    need_data()
    sentinel = dict(REAL[0], id=-7, timestamp=2**64)  # after anything: ends the run
    served = [x for x in items if isinstance(x, str | dict)] + [sentinel]
    seen: list[str] = []
    with running(FakeLeapService(served, profile=profile, port=0, speed=1000)) as svc:
        src = LeapWebSocketSource(svc.url, on_message=seen.append, connect_timeout_s=5)
        for frame in src:
            _check_good(frame)
            if frame.frame_id == -7:
                break
        src.close()
    s = src.stats
    assert s.frames + s.dropped + s.other == len(seen)  # every message accounted for
    assert s.dropped == sum(s.reasons.values())
