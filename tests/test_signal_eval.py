"""The trigger's targets on labelled generated sessions (issue 4: >= 99 % detected, no false pick, latency
<= 120 ms median), through the same functions `palmpick bench signal` reports."""

from __future__ import annotations

import importlib.util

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
