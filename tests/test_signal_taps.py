"""Taps, double taps and the pick trigger, on frames built here and on the real recordings."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from palmpick.errors import ConfigError
from palmpick.signal.taps import TapConfig, TapDetector, motion_start
from palmpick.signal.trigger import PickTrigger, TriggerConfig

try:
    from tests.signal_frames import make_frames
except ImportError:  # pragma: no cover
    from signal_frames import make_frames

MIDDLE, INDEX, RING = 2, 1, 3


def run(frames, trigger=None):
    trig = trigger or PickTrigger()
    taps, picks = [], []
    for f in frames:
        t, p = trig.update(f)
        taps += t
        if p is not None:
            picks.append(p)
    return taps, picks


def test_one_dip_is_one_tap_recognised_soon_after_its_lowest_point():
    frames = make_frames(1.5, [(MIDDLE, 0.6, 25.0)])
    taps, picks = run(frames)
    assert len(taps) == 1 and taps[0].fingers == {"middle"} and not picks
    t0 = frames[0].timestamp_us
    assert abs((taps[0].t_low_us - t0) * 1e-6 - 0.6) <= 0.01
    assert 0 < taps[0].t_detect_us - taps[0].t_low_us <= 80_000
    assert taps[0].depth_mm == pytest.approx(25.0, abs=2.0)


@pytest.mark.parametrize("gap_s", [0.15, 0.25, 0.3, 0.38])
def test_two_dips_of_a_finger_within_the_window_pick_once(gap_s):
    frames = make_frames(2.0, [(MIDDLE, 0.6, 25.0), (MIDDLE, 0.6 + gap_s, 25.0)])
    taps, picks = run(frames)
    assert len(taps) == 2 and len(picks) == 1
    p = picks[0]
    second_low = frames[0].timestamp_us + int((0.6 + gap_s) * 1e6)
    assert 0 < p.timestamp_us - second_low <= 120_000
    assert p.fingers == ("middle",)
    assert p.latency_us == p.timestamp_us - taps[1].t_low_us


def test_taps_too_far_apart_do_not_pick():
    taps, picks = run(make_frames(2.5, [(MIDDLE, 0.6, 25.0), (MIDDLE, 1.2, 25.0)]))
    assert len(taps) == 2 and not picks


def test_taps_of_different_fingers_are_no_double_tap():
    taps, picks = run(make_frames(2.0, [(INDEX, 0.6, 25.0), (RING, 0.9, 25.0)]))
    assert len(taps) == 2 and not picks


def test_simultaneous_dips_of_several_fingers_are_one_tap():
    frames = make_frames(
        2.0,
        [
            (INDEX, 0.60, 22.0),
            (MIDDLE, 0.61, 30.0),
            (RING, 0.63, 20.0),
            (MIDDLE, 0.92, 28.0),
            (RING, 0.93, 25.0),
        ],
    )
    taps, picks = run(frames)
    assert len(taps) == 2
    assert taps[0].fingers == {"index", "middle", "ring"}
    assert taps[1].fingers == {"middle", "ring"}
    # the pick fires on the first shared finger back up; it does not wait for the others
    assert len(picks) == 1 and set(picks[0].fingers) <= {"middle", "ring"} and picks[0].fingers


def test_dips_while_the_palm_sweeps_do_not_count():
    frames = make_frames(2.0, [(MIDDLE, 0.6, 25.0), (MIDDLE, 0.9, 25.0)], palm_velocity=(300.0, 0.0, 0.0))
    taps, picks = run(frames)
    assert not taps and not picks
    slow = make_frames(2.0, [(MIDDLE, 0.6, 25.0), (MIDDLE, 0.9, 25.0)], palm_velocity=(60.0, 0.0, 0.0))
    assert len(run(slow)[1]) == 1  # a palm drifting at 60 mm/s still taps


def test_slow_or_shallow_dips_are_not_taps():
    slow = make_frames(3.0, [(MIDDLE, 1.2, 25.0)], down_s=0.9, up_s=0.9)
    shallow = make_frames(1.5, [(MIDDLE, 0.6, 4.0)])
    huge = make_frames(1.5, [(MIDDLE, 0.6, 120.0)])
    for frames in (slow, shallow, huge):
        assert run(frames) == ([], [])


def test_one_pick_per_double_tap_then_refractory():
    # a triple tap is one double tap (and a spare tap), and a double tap inside the refractory time is ignored
    frames = make_frames(
        3.0,
        [
            (MIDDLE, 0.5, 25.0),
            (MIDDLE, 0.8, 25.0),
            (MIDDLE, 1.1, 25.0),
            (MIDDLE, 1.3, 25.0),
            (MIDDLE, 1.6, 25.0),
        ],
    )
    taps, picks = run(frames)
    assert len(taps) == 5 and len(picks) == 1
    # after the refractory time, a new double tap picks again
    later = make_frames(
        4.0, [(MIDDLE, 0.5, 25.0), (MIDDLE, 0.8, 25.0), (MIDDLE, 2.5, 25.0), (MIDDLE, 2.8, 25.0)]
    )
    assert len(run(later)[1]) == 2


def test_protocol_v1_fingers_without_type_still_double_tap():
    frames = make_frames(2.0, [(MIDDLE, 0.6, 25.0), (MIDDLE, 0.9, 25.0)], v1=True)
    taps, picks = run(frames)
    assert len(taps) == 2 and len(picks) == 1 and picks[0].hand == "id1"


def test_a_hand_that_vanishes_mid_tap_gives_no_tap():
    frames = make_frames(2.0, [(MIDDLE, 0.6, 25.0), (MIDDLE, 0.9, 25.0)])
    t0 = frames[0].timestamp_us
    # the hand is lost from 0.85 s for half a second: the second dip's return is never seen
    cut = [
        f if not (0.85e6 <= f.timestamp_us - t0 <= 1.35e6) else type(f)(f.timestamp_us, f.frame_id)
        for f in frames
    ]
    taps, picks = run(cut)
    assert len(taps) == 1 and not picks


def test_lower_frame_rate_54fps():
    frames = make_frames(2.0, [(MIDDLE, 0.6, 30.0), (MIDDLE, 0.9, 30.0)], fps=54.0)
    taps, picks = run(frames)
    assert len(picks) == 1 and picks[0].latency_us <= 120_000


def test_pinch_and_grab_triggers():
    from dataclasses import replace

    frames = make_frames(3.0, [])
    t0 = frames[0].timestamp_us

    def strength(f, key):
        t = (f.timestamp_us - t0) * 1e-6
        s = 0.95 if 0.5 <= t <= 1.2 or 2.0 <= t <= 2.1 else 0.1  # a held pinch, then a 0.1 s flick
        return replace(f, hands=(replace(f.hands[0], **{key: s}),))

    for key, gesture in (("pinch_strength", "pinch"), ("grab_strength", "grab")):
        fr = [strength(f, key) for f in frames]
        _, picks = run(fr, PickTrigger(TriggerConfig(gesture=gesture)))
        assert len(picks) == 1 and picks[0].gesture == gesture  # the flick is shorter than hold_s
        assert (picks[0].timestamp_us - t0) * 1e-6 == pytest.approx(0.65, abs=0.02)
        assert run(fr)[1] == []  # the default double tap ignores pinches


@pytest.mark.parametrize(
    "raw, field",
    [
        ({"gesture": "wink"}, "trigger.gesture"),
        ({"refractory_s": -1}, "trigger.refractory_s"),
        ({"strength_off": 0.9}, "trigger.strength_off"),
        ({"tap": {"window_s": 0}}, "trigger.tap.window_s"),
        ({"tap": {"min_gap_s": 0.5}}, "trigger.tap.min_gap_s"),
        ({"tap": {"max_depth_mm": 5}}, "trigger.tap.max_depth_mm"),
        ({"tap": {"speed": 5}}, "trigger.tap"),
        ({"when": 1}, "trigger"),
    ],
)
def test_trigger_config_errors_name_the_field(raw, field):
    with pytest.raises(ConfigError) as exc:
        TriggerConfig.from_dict(raw)
    assert exc.value.field == field


def test_paper_toml_trigger(config):
    assert config.trigger.gesture == "double_tap"
    assert config.trigger.tap == TapConfig()
    assert config.trigger.tap.window_s < 0.5


def test_detector_reset():
    det = TapDetector()
    frames = make_frames(1.5, [(MIDDLE, 0.6, 25.0)])
    first = [len(det.update(f)[0]) for f in frames]
    det.reset()
    assert [len(det.update(f)[0]) for f in frames] == first
    assert np.sum(first) == 1


def test_v1_ids_that_change_mid_gesture_keep_the_finger_through_the_typer():
    """Protocol v1: no types, and the pointable ids change (here every 15 frames, between the two taps too).
    The source's FingerTyper (palmpick.hand.fingers) infers the types from the hand's geometry; the double
    tap is then seen on the same finger."""
    from dataclasses import replace

    from palmpick.hand.fingers import FingerTyper

    frames = make_frames(2.0, [(MIDDLE, 0.6, 25.0), (MIDDLE, 0.9, 25.0)], v1=True)
    typer = FingerTyper()
    typed = []
    for i, f in enumerate(frames):
        h = f.hands[0]
        fingers = [replace(x, id=x.id + 100 * (i // 15)) for x in h.fingers]
        h = replace(h, fingers=tuple(typer.assign(h, fingers)))
        typed.append(replace(f, hands=(h,)))
    assert {x.type for x in typed[100].hands[0].fingers} == {0, 1, 2, 3, 4}
    taps, picks = run(typed)
    assert len(picks) == 1 and picks[0].fingers == ("middle",)
    # without the typer each id is its own finger: the dips are cut into pieces of 15 frames, and no tap or
    # double tap is claimed from pieces of different ids
    untyped = [
        replace(
            f,
            hands=(
                replace(
                    f.hands[0],
                    fingers=tuple(replace(x, id=x.id + 100 * (i // 15)) for x in f.hands[0].fingers),
                ),
            ),
        )
        for i, f in enumerate(frames)
    ]
    assert run(untyped)[1] == []


def test_bad_frames_raise_and_change_nothing():
    from dataclasses import replace

    from palmpick.signal.base import SignalError

    frames = make_frames(2.0, [(MIDDLE, 0.6, 25.0), (MIDDLE, 0.9, 25.0)])
    good = PickTrigger()
    bad = PickTrigger()
    out_good, out_bad = [], []
    for i, f in enumerate(frames):
        if i == 70:  # in the middle of the first dip
            h = f.hands[0]
            nan_tip = replace(h.fingers[2], tip_position=(float("nan"), 0.0, 0.0))
            for broken in (
                replace(f, hands=(replace(h, fingers=(*h.fingers[:2], nan_tip, *h.fingers[3:])),)),
                replace(f, hands=(replace(h, palm_position=(0.0, float("inf"), 0.0)),)),
                replace(f, timestamp_us=frames[i - 1].timestamp_us),  # time does not advance
            ):
                with pytest.raises(SignalError):
                    bad.update(broken)
        out_good.append(good.update(f)[1])
        out_bad.append(bad.update(f)[1])
    assert [p is not None for p in out_good] == [p is not None for p in out_bad]
    assert sum(p is not None for p in out_bad) == 1


@settings(max_examples=40, deadline=None)
@given(
    gap=st.floats(0.16, 0.8),
    same=st.booleans(),
    depth=st.floats(12.0, 45.0),
    fps=st.sampled_from([54.0, 110.0]),
    seed=st.integers(0, 1000),
)
def test_two_taps_pick_exactly_when_one_finger_taps_twice_within_the_window(gap, same, depth, fps, seed):
    window = TapConfig().window_s
    if abs(gap - window) < 0.03:
        gap = window - 0.03  # sampling moves the measured lowest points by up to a frame: keep off the edge
    second = MIDDLE if same else RING
    half = min(0.12, 0.45 * gap)
    frames = make_frames(
        2.5, [(MIDDLE, 0.6, depth), (second, 0.6 + gap, depth)], fps=fps, seed=seed, down_s=half, up_s=half
    )
    taps, picks = run(frames)
    group = TapConfig().group_s
    if same or gap > group + 0.03:
        assert len(taps) == 2
    elif gap < group - 0.03:
        assert len(taps) == 1 and taps[0].fingers == {"middle", "ring"}  # two fingers, one tap
    assert len(picks) == (1 if same and gap <= window else 0)


def test_robot_toml_sets_the_gesture_and_names_a_bad_field(tmp_path):
    from importlib import resources

    from palmpick.config import load_config

    text = resources.files("palmpick.configs").joinpath("paper.toml").read_text()
    assert 'gesture = "double_tap"' in text
    good = tmp_path / "pinch.toml"
    good.write_text(text.replace('gesture = "double_tap"', 'gesture = "pinch"'))
    assert load_config(good).trigger.gesture == "pinch"
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("window_s = 0.40", "window_s = -1"))
    with pytest.raises(ConfigError) as exc:
        load_config(bad)
    assert exc.value.field == "trigger.tap.window_s"


# -- the onset: where the finger left its rest (the start of Table 4's double-tap duration) ------------


def onset_errors_frames(frames, dips, fps, down_s):
    """Each detected tap's onset minus the true start of its downward stroke, in frames."""
    det = TapDetector()
    taps = [tap for f in frames for tap in det.update(f)[0]]
    assert len(taps) == len(dips)
    t0 = frames[0].timestamp_us
    return [
        (tap.t_onset_us - t0 - (t_low - down_s) * 1e6) * fps / 1e6
        for tap, (_, t_low, _) in zip(taps, dips, strict=True)
    ]


US = 1e-3  # frames: timestamps are whole microseconds


@pytest.mark.parametrize("fps", [30.0, 54.0, 110.0])
@pytest.mark.parametrize("down_s", [0.06, 0.12, 0.25])
def test_a_perfectly_still_fingers_onset_is_its_last_unmoved_frame(fps, down_s):
    # a flat stretch of 0.6 s before the stroke: the baseline window's first sample is 0.2-0.4 s early
    dips = [(MIDDLE, 0.6 + down_s, 25.0)]
    frames = make_frames(1.8, dips, fps=fps, noise_mm=0.0, down_s=down_s)
    for err in onset_errors_frames(frames, dips, fps, down_s):
        assert -1.0 - US <= err <= US, f"onset {err:+.2f} frames from the start of the stroke"


@pytest.mark.parametrize("fps", [54.0, 110.0])
@pytest.mark.parametrize("seed", range(6))
def test_a_noisy_fingers_onset_is_within_two_frames_of_the_stroke_start(fps, seed):
    # 0.3 mm per axis on palm and tip: ~0.4 mm on the dip, as the recordings' resting fingers
    dips = [(MIDDLE, 0.7 + 0.011 * seed, 25.0), (INDEX, 1.6, 18.0)]
    frames = make_frames(2.2, dips, fps=fps, noise_mm=0.3, seed=seed, down_s=0.1)
    for err in onset_errors_frames(frames, dips, fps, 0.1):
        assert abs(err) <= 2.0 + US, f"onset {err:+.2f} frames from the start of the stroke"


@pytest.mark.parametrize("noise_mm", [0.0, 0.3])
def test_the_second_taps_onset_is_where_the_finger_turned_back_down(noise_mm):
    # lowest points 0.25 s apart with 0.12 s strokes: the finger rests ~10 ms between the taps; a baseline
    # search that ran back over the first tap's return would date the second onset up to ~0.1 s early
    fps = 110.0
    dips = [(MIDDLE, 0.6, 25.0), (MIDDLE, 0.85, 25.0)]
    frames = make_frames(1.6, dips, fps=fps, noise_mm=noise_mm, seed=3)
    taps, picks = run(frames)
    assert len(taps) == 2 and len(picks) == 1
    t0 = frames[0].timestamp_us
    second_start = t0 + (0.85 - 0.12) * 1e6
    assert abs(taps[1].t_onset_us - second_start) * fps / 1e6 <= 2.0
    # the pick's gesture time runs from the first stroke's start
    assert abs(picks[0].onset_us - (t0 + (0.6 - 0.12) * 1e6)) * fps / 1e6 <= 2.0


def test_the_synthetic_operators_tap_onsets_are_found_to_a_frame():
    from palmpick.hand.sources.synthetic.operator import SyntheticOperator

    op = SyntheticOperator(seed=4, noise="recorded")
    frames = [
        *op.dwell(1.0),
        *op.tap(2, 0.3),
        *op.dwell(0.4),
        *op.tap(2, 0.35, finger="middle"),
        *op.dwell(0.5),
    ]
    taps, picks = run(frames)
    assert len(taps) == len(op.taps) == 4 and len(picks) == 1
    for tap, truth in zip(taps, op.taps, strict=True):
        assert abs(tap.t_onset_us - truth.onset_us) <= 1e6 / op.rate_hz


def test_motion_start_refuses_indices_outside_the_samples():
    d = np.zeros(10)
    with pytest.raises(ValueError, match="lo 12"):
        motion_start(d, 12, 1.0)
    with pytest.raises(ValueError, match="first 5"):
        motion_start(d, 3, 1.0, first=5)


@pytest.mark.parametrize("first_mm, picks", [(9.0, 0), (13.0, 1), (35.0, 1)])
def test_a_double_taps_taps_are_alike_in_depth(first_mm, picks):
    """A 9 mm flicker 0.2 s before a 35 mm tap of the same finger is no double tap (over 3x shallower: at
    60 fps noise and a following finger made exactly this pair); 13 mm and 35 mm is one."""
    frames = make_frames(
        2.0, [(MIDDLE, 0.6, first_mm), (MIDDLE, 0.8, 35.0)], fps=60.0, down_s=0.08, up_s=0.08
    )
    taps, got = run(frames)
    assert len(taps) == 2  # both are taps; only the pair is refused
    assert len(got) == picks


def test_a_fingertip_spike_on_a_strokes_start_splits_no_double_tap():
    """tap_operator session 4 at 60 fps with its fingertip jumps (as `bench signal` injects them): one lands
    on the index's first sample of a stroke, 4.6 mm up along the normal: under the clip's 5 mm, it made a
    one-sample 8 mm tap 0.1 s before the stroke's lowest point, which paired with it (the real double tap
    was missed and a pick came 130 ms early). The sample before it lies at the bottom: no tap. (The depth
    ratio would refuse that pair too: it is off here, so the width rule is what is tested.)"""
    from palmpick.benchmarks.tap_operator import session
    from palmpick.benchmarks.tracker_artifacts import ARTIFACTS

    s = session(4, 10, fps=60.0)
    frames = ARTIFACTS["jump_tip"](s.frames, s.double_taps, np.random.default_rng(50_004))
    taps, picks = run(frames, PickTrigger(TriggerConfig(tap=TapConfig(max_depth_ratio=1000.0))))
    lows = [b for _a, b in s.double_taps]
    matched = [p for p in picks if any(b - 50_000 <= p.timestamp_us <= b + 300_000 for b in lows)]
    assert len(picks) == len(matched) == 10
