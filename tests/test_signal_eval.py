"""The trigger's targets on labelled generated sessions (>= 99 % detected, no false pick, latency
<= 120 ms median), through the same functions `palmpick bench signal` reports."""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest

from palmpick.benchmarks.signal import operator_trigger, synthetic_trigger
from palmpick.benchmarks.tap_operator import session


def test_tap_operator_sessions_are_labelled():
    s = session(0, trials=3)
    assert len(s.double_taps) == 3
    t = [f.timestamp_us for f in s.frames]
    assert all(b > a for a, b in zip(t, t[1:], strict=False))
    for first, second in s.double_taps:
        assert 150_000 <= second - first <= 380_000


def test_double_taps_of_the_tap_operator(config):
    r = synthetic_trigger(config, sessions=4, trials=10)
    assert r["double_taps"] == 40
    assert r["detection_rate"] >= 0.99
    assert r["false_picks"] == 0  # single taps, slow curls and double taps during palm sweeps between trials
    assert r["latency_ms_median"] <= 120


@pytest.mark.skipif(
    importlib.util.find_spec("palmpick.hand.sources.synthetic") is None, reason="no SyntheticOperator"
)
def test_double_taps_of_the_synthetic_operator(config):
    r = operator_trigger(config, sessions=2)
    assert r["double_taps"] == 32
    assert r["detection_rate"] >= 0.99 and r["false_picks"] == 0
    assert r["latency_ms_median"] <= 120


@pytest.mark.skipif(
    importlib.util.find_spec("palmpick.hand.sources.synthetic") is None, reason="no SyntheticOperator"
)
@pytest.mark.parametrize("gesture, expected", [("double_tap", 0), ("pinch", 1), ("grab", 2)])
def test_fists_and_pinches_of_the_synthetic_operator(gesture, expected):
    """A long fist, a pinch, then two quick fists 0.5 s apart: fists are no double tap; the pinch trigger fires
    once on the pinch; the grab trigger on the long fist and on the first quick one (the second falls in the
    1 s refractory time)."""
    from palmpick.hand.sources.synthetic.operator import SyntheticOperator
    from palmpick.signal.trigger import PickTrigger, TriggerConfig

    for seed, noise in ((0, "paper"), (1, "recorded")):
        op = SyntheticOperator(seed=seed, noise=noise)
        frames = [
            *op.dwell(0.5),
            *op.grab(hold_s=0.5),
            *op.dwell(1.5),
            *op.pinch(hold_s=0.5),
            *op.dwell(1.5),
            *op.grab(hold_s=0.1),
            *op.dwell(0.3),
            *op.grab(hold_s=0.1),
            *op.dwell(1.5),
        ]
        trig = PickTrigger(TriggerConfig(gesture=gesture))
        picks = [p for f in frames for p in [trig.update(f)[1]] if p is not None]
        assert len(picks) == expected, (seed, [p.as_event() for p in picks])


def test_one_pick_matches_one_double_tap_and_the_rest_are_false():
    from types import SimpleNamespace

    from palmpick.benchmarks.signal import Tally

    lows = [1_000_000, 2_000_000]
    picks = [SimpleNamespace(timestamp_us=t) for t in (1_030_000, 1_060_000, 2_400_000, 5_000_000)]
    t = Tally()
    t.add([], picks, lows, distractors=4)
    r = t.summary()
    # 1.03 s matches the first; 1.06 s may not match it again nor the second (too early); 2.4 s is 400 ms late
    assert (r["detected"], r["false_picks"], r["latency_ms_median"]) == (1, 3, 30.0)
    assert r["false_per_100_distractors"] == 75.0 and r["goals_met"]["detection"] is False


@pytest.mark.parametrize("artifact", ["jump_hand", "jump_palm", "jump_tip"])
@pytest.mark.parametrize("fps", [60.0, 200.0])
def test_single_frame_jumps_inside_every_double_tap_miss_none(config, artifact, fps):
    """One jump inside every double tap (and more elsewhere): every one is still picked, no distractor is."""
    from palmpick.benchmarks.signal import synthetic_trigger

    r = synthetic_trigger(config, sessions=1, trials=10, fps=fps, artifact=artifact)
    assert r["double_taps"] == 10
    assert r["detected"] == 10 and r["false_picks"] == 0
    assert r["latency_ms_median"] <= 60
    assert r["rejected_per_min"] > 0  # the jumps were there and were counted


@pytest.mark.parametrize("noise", ["paper", "recorded"])
def test_the_operators_truth_holds_its_sway_not_its_tremor_or_noise(noise):
    """The filter figures on the SyntheticOperator score against the palm the arm should follow: its planned
    path plus its postural sway (a slow wander of several mm: the hand really moving). What is left between
    measured and truth is the tremor (0.1 mm at 8-12 Hz) and the sensor's noise (0.08-0.1 mm): a tenth of a
    millimetre or so, where the sway alone is 0.5-6.5 mm per axis."""
    from palmpick.benchmarks.signal import operator_path
    from palmpick.hand.sources.synthetic import NOISE_PROFILES
    from palmpick.signal.metrics import rest_path_per_s

    p = operator_path(0, noise)
    residual = (p.measured - p.truth).std(axis=0)
    resting = ~p.reaching & np.isfinite(p.rest_age_s)
    sway_path = rest_path_per_s(p.t_us, p.truth, resting)
    print(f"{noise}: residual std {np.round(residual, 3)} mm, the truth's path at rest {sway_path:.1f} mm/s")
    prof = NOISE_PROFILES[noise]
    assert np.all(residual <= 2.0 * math.hypot(prof.tremor_mm / math.sqrt(2.0), prof.sensor_mm))
    assert sway_path > 3.0  # the truth at rest is not still: the sway is in it
