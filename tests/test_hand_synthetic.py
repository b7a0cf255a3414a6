"""The synthetic operator: reproducible, human-like reaches, noise of the paper's and the recordings' size,
finger taps a tap detector can see, and frames that are valid Leap frames."""

from __future__ import annotations

import numpy as np
import pytest

from palmpick.hand.parse import parse_frame
from palmpick.hand.sources.synthetic import SyntheticOperator
from palmpick.hand.sources.synthetic.minimum_jerk import shape
from palmpick.record.leap_json import frame_to_leap_json

TABLE3_RANGE_MM = np.array([2.0, 1.9, 1.4])  # paper Table 3 averages: X, Y, Z (printed as X, Z, Y)


def _palms(frames) -> np.ndarray:
    return np.array([f.hands[0].palm_position for f in frames])


def test_same_seed_same_frames_other_seed_other_frames():
    def run(seed):
        op = SyntheticOperator(seed)
        return list(op.reach((50, 240, 20))) + list(op.tap(2)) + list(op.dwell(0.2))

    assert run(7) == run(7)
    assert run(7) != run(8)


def test_a_reach_ends_on_the_target_with_corrective_submovements():
    n_peaks = []
    for seed in range(20):
        op = SyntheticOperator(seed, noise="none")
        start = op.position.copy()
        target = np.array([90.0, 260.0, 40.0])
        frames = list(op.reach(target))
        truth = np.array([t.palm_mm for t in op.truth])
        assert truth[-1] == pytest.approx(target, abs=1e-6)
        assert _palms(frames) == pytest.approx(truth)  # noise "none": measured is the truth
        speed = np.linalg.norm(np.diff(np.vstack([start, truth]), axis=0), axis=1) * op.rate_hz
        assert speed[0] < 20 and speed[-1] < 20  # starts and ends at rest
        d = float(np.linalg.norm(target - start))
        assert 1.875 * d / (len(frames) / op.rate_hz) * 0.8 < speed.max() < 1500  # human reach speeds
        peaks = [i for i in range(1, len(speed) - 1) if speed[i] > speed[i - 1] and speed[i] >= speed[i + 1]]
        n_peaks.append(len([i for i in peaks if speed[i] > 5]))
        # the primary stroke undershoots: at the first speed minimum the palm is short of the target
        along = (truth - start) @ (target - start) / d
        assert along.max() < d + 0.15 * d
    assert np.mean(np.array(n_peaks) >= 2) >= 0.8  # most reaches show a corrective sub-movement


def test_without_correction_a_reach_is_one_minimum_jerk_stroke():
    op = SyntheticOperator(1, noise="none")
    start = op.position.copy()
    target = np.array([-60.0, 180.0, 30.0])
    frames = list(op.reach(target, duration_s=0.8, corrective=False))
    t = np.arange(1, len(frames) + 1) / op.rate_hz
    expect = start + np.outer(shape(t / 0.8), target - start)
    assert _palms(frames) == pytest.approx(expect, abs=1e-9)
    v = np.array([f.hands[0].palm_velocity for f in frames])
    peak = np.linalg.norm(v, axis=1).max()
    assert peak == pytest.approx(1.875 * np.linalg.norm(target - start) / 0.8, rel=0.03)  # bell peak


def test_paper_noise_matches_table3_fluctuation_ranges():
    ranges = []
    for seed in range(80):
        op = SyntheticOperator(seed, noise="paper")
        ranges.append(np.ptp(_palms(op.dwell(1.0)), axis=0))
    mean = np.mean(ranges, axis=0)
    assert mean == pytest.approx(TABLE3_RANGE_MM, rel=0.12)


def test_recorded_noise_is_like_the_real_still_hands():
    stds, steps, ac = [], [], []
    for seed in range(30):
        op = SyntheticOperator(seed, noise="recorded")
        p = _palms(op.dwell(2.0))
        a = np.c_[np.ones(len(p)), np.arange(len(p))]
        x = p - a @ np.linalg.lstsq(a, p, rcond=None)[0]
        stds.append(x.std(axis=0))
        steps.append(np.diff(p, axis=0).std(axis=0))
        ac.append([np.corrcoef(x[:-6, i], x[6:, i])[0, 1] for i in range(3)])  # lag 6 frames = 55 ms
    s, d, c = np.mean(stds, 0), np.mean(steps, 0), np.mean(ac, 0)
    assert np.all((s > 1.0) & (s < 5.0))  # README: "With the palm held still, the std is ~1-5 mm per axis"
    assert np.all(d < 0.5)  # frame-to-frame steps of the recordings: 0.1-0.5 mm
    assert np.all((c > 0.8) & (c < 0.97))  # their autocorrelation at ~50 ms: 0.84-0.95


def test_a_tap_dips_the_finger_not_the_palm():
    op = SyntheticOperator(3, noise="none")
    frames = list(op.tap(n=2, interval_s=0.3, finger="middle", depth_mm=30.0))
    assert [t.finger for t in op.taps] == ["middle", "middle"]
    assert op.taps[1].onset_us - op.taps[0].onset_us == pytest.approx(300_000, abs=1)
    rel = np.array(
        [np.subtract(f.hands[0].fingers[2].tip_position, f.hands[0].palm_position) for f in frames]
    )
    down = rel @ np.array(frames[0].hands[0].palm_normal)
    assert down.max() - down.min() == pytest.approx(30.0, abs=1.5)
    ring = np.array(
        [np.subtract(f.hands[0].fingers[3].tip_position, f.hands[0].palm_position) for f in frames]
    )
    assert (
        3.0 < np.ptp(ring @ np.array(frames[0].hands[0].palm_normal)) < 12.0
    )  # a neighbour follows a little
    assert np.ptp(_palms(frames), axis=0).max() < 1e-9


def test_a_double_tap_triggers_one_pick_and_a_reach_none():
    from palmpick.signal.trigger import PickTrigger

    for seed in range(8):
        op = SyntheticOperator(seed)
        moving = list(op.dwell(0.3)) + list(op.reach((60, 230, 30))) + list(op.dwell(0.6))
        tapping = list(op.tap(2, 0.3)) + list(op.dwell(1.0))
        trig = PickTrigger()
        picks_moving = [p for f in moving if (p := trig.update(f)[1])]
        picks_tap = [p for f in tapping if (p := trig.update(f)[1])]
        assert picks_moving == [] and len(picks_tap) == 1
        assert op.taps[0].onset_us <= picks_tap[0].timestamp_us <= op.taps[1].end_us + 300_000


def test_a_lost_hand_returns_with_a_new_id():
    op = SyntheticOperator(0)
    before = list(op.dwell(0.1))
    gone = list(op.lose(0.2))
    after = list(op.dwell(0.1))
    assert all(f.hands == () for f in gone) and len(gone) == 22
    assert after[0].hands[0].id != before[-1].hands[0].id
    assert [t.phase for t in op.truth[len(before) : len(before) + 22]] == ["lost"] * 22


def test_frames_are_valid_leap_frames_at_110_hz():
    op = SyntheticOperator(5, side="left")
    frames = list(op.reach((-50, 210, 10))) + list(op.tap(2))
    for f in frames:
        assert parse_frame(frame_to_leap_json(f)) == f  # survives the wire format unchanged
    dt = np.diff([f.timestamp_us for f in frames])
    assert np.all(dt > 0) and np.median(dt) == pytest.approx(1e6 / 110, rel=0.05)
    h = frames[0].hands[0]
    assert h.side == "left" and [x.type for x in h.fingers] == [0, 1, 2, 3, 4]
    assert h.fingers[0].tip_position[0] > h.fingers[4].tip_position[0]  # a left thumb is at +x


def test_bad_arguments_are_refused():
    op = SyntheticOperator(0)
    with pytest.raises(ValueError, match="target_mm"):
        list(op.reach((1, float("nan"), 2)))
    with pytest.raises(ValueError, match="finger"):
        list(op.tap(finger="toe"))
    with pytest.raises(ValueError, match="noise"):
        SyntheticOperator(0, noise="loud")


@pytest.mark.parametrize("gesture", ["pinch", "grab"])
def test_pinch_and_grab_trigger_their_pick_once(gesture):
    from palmpick.signal.trigger import PickTrigger, TriggerConfig

    op = SyntheticOperator(4)
    frames = list(op.dwell(0.3)) + list(getattr(op, gesture)(hold_s=0.5)) + list(op.dwell(0.5))
    strength = [getattr(f.hands[0], f"{gesture}_strength") for f in frames]
    assert max(strength) == pytest.approx(1.0) and strength[0] == 0.0 and strength[-1] == 0.0
    trig = PickTrigger(TriggerConfig(gesture=gesture))
    picks = [p for f in frames if (p := trig.update(f)[1])]
    assert len(picks) == 1 and picks[0].gesture == gesture
    other = "grab" if gesture == "pinch" else "pinch"
    assert max(getattr(f.hands[0], f"{other}_strength") for f in frames) == 0.0
