"""The pick trigger under a real tracker's artifacts, on the real double tap spliced from finger-tap-54fps.

The Leap re-fits its hand model now and then and reports the whole hand 10-30 mm away for one frame; the
fingertips' dips relative to the palm do not change, but a palm gate that reads the raw palm saw a 20 mm
jump in one 18 ms frame (~1 m/s over its 60 ms span) and vetoed the tap: the double tap was missed.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from palmpick.hand.sources.replay import read_recording
from palmpick.signal.splice import splice_double_tap
from palmpick.signal.trigger import PickTrigger

try:
    from tests.hand_fixtures import data_file
except ImportError:  # pragma: no cover
    from hand_fixtures import data_file

FINGER_TAP = "leapjs-plugins/decoded/finger-tap-54fps.json"


def spliced(gap_s: float = 0.3):
    frames, low1, low2 = splice_double_tap(list(read_recording(data_file(FINGER_TAP))), gap_s)
    return frames, low1, low2


def moved(frame, palm=(0.0, 0.0, 0.0), tips=(0.0, 0.0, 0.0), only_finger: int | None = None):
    """The frame with its palm moved by `palm` and its fingertips (or one of them) by `tips`, in mm."""
    dp, dt = np.asarray(palm, float), np.asarray(tips, float)

    def tip(f):
        if only_finger is not None and f.type != only_finger:
            return f
        return replace(f, tip_position=tuple(float(v) for v in np.asarray(f.tip_position) + dt))

    hands = tuple(
        replace(
            h,
            palm_position=tuple(float(v) for v in np.asarray(h.palm_position) + dp),
            fingers=tuple(tip(f) for f in h.fingers),
        )
        for h in frame.hands
    )
    return replace(frame, hands=hands)


def run(frames, trig: PickTrigger | None = None):
    trig = trig or PickTrigger()
    picks = []
    for f in frames:
        _, p = trig.update(f)
        if p is not None:
            picks.append(p)
    return picks, trig


def tap_frames(frames, low1, low2):
    """Indices of the frames from the first tap's descent to the second tap's lowest point."""
    ts = [f.timestamp_us for f in frames]
    return list(range(ts.index(low1) - 6, ts.index(low2) + 1))


@pytest.mark.parametrize("mm", [10.0, 20.0, 30.0])
def test_one_whole_hand_jump_frame_inside_a_real_tap_still_picks_once(mm):
    frames, low1, low2 = spliced()
    assert len(run(frames)[0]) == 1  # the clean splice picks
    wrong = {}  # jump frame -> picks, latency ms
    idx = tap_frames(frames, low1, low2)
    for i in idx:
        jumped = list(frames)
        jumped[i] = moved(frames[i], palm=(mm, 0.0, 0.0), tips=(mm, 0.0, 0.0))  # the whole hand, rigidly
        picks, trig = run(jumped)
        late = [round((p.timestamp_us - low2) / 1e3) for p in picks]
        if len(picks) != 1 or not 0 < late[0] <= 120:
            wrong[i] = late
    print(f"{len(idx)} frames each jumped {mm} mm in turn; wrong: {wrong}")
    assert wrong == {}


def test_a_rejected_frame_is_counted():
    frames, low1, low2 = spliced()
    i = tap_frames(frames, low1, low2)[10]
    jumped = list(frames)
    jumped[i] = moved(frames[i], palm=(25.0, 0.0, 0.0), tips=(25.0, 0.0, 0.0))
    picks, trig = run(jumped)
    assert len(picks) == 1
    assert trig.taps.rejected_frames == 1
    _, clean = run(frames)
    assert clean.taps.rejected_frames == 0 and clean.taps.clipped_tips == 0


@pytest.mark.parametrize("kind", ["palm", "middle_tip"])
@pytest.mark.parametrize("mm", [10.0, 20.0, 30.0])
def test_a_palm_or_fingertip_alone_jumping_for_one_frame_changes_nothing(kind, mm):
    """A palm alone jumping along its normal shifts every dip by the jump; the tapping fingertip alone, its
    own dip: one frame of either, anywhere in the double tap, neither vetoes it nor adds a pick."""
    frames, low1, low2 = spliced()
    n = np.asarray(frames[0].hands[0].palm_normal)
    wrong, counted = {}, 0
    idx = tap_frames(frames, low1, low2)
    for i in idx:
        for sign in (1.0, -1.0):
            jumped = list(frames)
            if kind == "palm":
                jumped[i] = moved(frames[i], palm=sign * mm * n)
            else:
                jumped[i] = moved(frames[i], tips=sign * mm * n, only_finger=2)
            picks, trig = run(jumped)
            late = [round((p.timestamp_us - low2) / 1e3) for p in picks]
            counted += trig.taps.rejected_frames + trig.taps.clipped_tips
            if len(picks) != 1 or not 0 < late[0] <= 120:
                wrong[(i, sign)] = late
    print(f"{kind} {mm} mm at {len(idx)} frames x 2 signs: wrong {wrong}, {counted} rejections counted")
    assert wrong == {}
    assert counted >= len(idx)  # every such frame shows up as a rejected frame or a clipped tip


def test_fingertip_spikes_on_one_real_tap_make_no_double_tap():
    """finger-tap-54fps as recorded: two taps ~1 s apart. A one-frame 20 mm dip spike of the middle finger
    0.1-0.3 s before or after either lowest point would pair with it as a double tap if it passed as a tap."""
    frames = list(read_recording(data_file(FINGER_TAP)))
    n = np.asarray(frames[0].hands[0].palm_normal)
    false = []
    for i in range(2, len(frames) - 2):
        spiked = list(frames)
        spiked[i] = moved(frames[i], tips=20.0 * n, only_finger=2)
        picks, _ = run(spiked)
        if picks:
            false.append(i)
    assert false == []


def test_the_real_double_tap_with_timestamp_jitter_picks_once_at_every_human_gap():
    """The real double tap spliced at each of the operator ranges' gaps (up to Table 4's longest, 367 ms),
    with each timestamp off by up to +-15 % of an interval and 10 % of the frames dropped, five seeded
    placements: every one picks exactly once, on the tapping finger's pair, within 100 ms of its second lowest
    point. (A 0.4 s splice, slower than any double tap of Table 4, sat on the detector's 0.40 s window, and
    jitter pushed one placement past it. At 0.2 s the middle finger comes back only to ~25 mm of its 42 mm
    between the strokes; measured from there the second stroke was over 3x shallower in two placements and
    the pick waited 270 ms for the ring finger's pair.)"""
    from palmpick.benchmarks.operator_ranges import RANGES
    from palmpick.benchmarks.tracker_artifacts import jitter

    recording = list(read_recording(data_file(FINGER_TAP)))
    lat = []
    for gap in RANGES.splice_gaps_s:
        frames, low1, low2 = splice_double_tap(recording, gap)
        for k in range(5):
            jittered = jitter(frames, [(low1, low2)], np.random.default_rng(70_000 + k))
            assert len(jittered) < len(frames)  # frames were dropped
            picks, _ = run(jittered)
            assert len(picks) == 1, (gap, k)
            assert "middle" in picks[0].fingers, (gap, k, picks[0].fingers)
            lat.append((picks[0].timestamp_us - low2) / 1e3)
    print("latencies (ms):", lat)
    assert all(0 <= v <= 100 for v in lat)
    assert np.median(lat) <= 60
