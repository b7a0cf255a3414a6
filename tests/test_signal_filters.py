"""The palm filters: the paper's dead zone (Table 3) and LWLR (eqs. 23-26), One Euro, spike rejection, the chain."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from palmpick.errors import ConfigError
from palmpick.signal.base import SignalError
from palmpick.signal.chain import FilterChain, FilterConfig, OneEuroConfig
from palmpick.signal.deadzone import DeadZone
from palmpick.signal.lwlr import LWLR
from palmpick.signal.metrics import figures
from palmpick.signal.one_euro import OneEuro
from palmpick.signal.outliers import SpikeRejector
from palmpick.signal.paths import reach_path

T0 = 1_000_000_000
DT = 9091  # 110 fps


def ramp(n: int, v=(100.0, -50.0, 20.0)) -> tuple[np.ndarray, np.ndarray]:
    t = T0 + DT * np.arange(n)
    x = np.array([0.0, 200.0, 0.0]) + np.outer((t - T0) * 1e-6, v)
    return t, x


# ---- dead zone (Table 3) -------------------------------------------------------------------------------------


def test_deadzone_holds_inside_the_table3_box_and_follows_outside():
    dz = DeadZone()  # widths 2.0 (x) x 1.9 (y) x 1.4 (z) mm: half-widths 1.0, 0.95, 0.7
    a = np.array([10.0, 200.0, 5.0])
    assert np.array_equal(dz.update(T0, a), a)
    for k, d in enumerate([(0.99, 0, 0), (0, -0.94, 0), (0, 0, 0.69), (-0.9, 0.9, -0.6)]):
        assert np.array_equal(dz.update(T0 + (k + 1) * DT, a + d), a)  # held exactly
    out = dz.update(T0 + 10 * DT, a + (0, 0, 0.75))  # z leaves its 0.7 mm half-width
    assert np.array_equal(out, a + (0, 0, 0.75))
    # re-anchored at the new point
    assert np.array_equal(dz.update(T0 + 11 * DT, a + (0, 0, 1.2)), a + (0, 0, 0.75))


def test_deadzone_output_never_more_than_half_width_from_input():
    rng = np.random.default_rng(1)
    dz = DeadZone()
    x = np.cumsum(rng.normal(0, 0.8, (500, 3)), axis=0)
    for i, p in enumerate(x):
        out = dz.update(T0 + i * DT, p)
        assert np.all(np.abs(out - p) <= dz.half + 1e-12)


# ---- LWLR (eqs. 23-26) -----------------------------------------------------------------------------------------


def test_centred_lwlr_is_exact_on_a_ramp_and_late_by_half_its_window():
    t, x = ramp(60)
    f = LWLR(window=11, tau_s=0.03, centred=True)
    assert f.delay_frames == 5
    out = np.stack([f.update(int(a), b) for a, b in zip(t, x, strict=True)])
    # a local linear fit reproduces a straight line: output at frame n is the input of frame n - 5
    np.testing.assert_allclose(out[10:], x[5:-5], atol=1e-9)


def test_causal_lwlr_has_no_delay_on_a_ramp():
    t, x = ramp(60)
    f = LWLR(window=11, tau_s=0.03, centred=False)
    out = np.stack([f.update(int(a), b) for a, b in zip(t, x, strict=True)])
    np.testing.assert_allclose(out[1:], x[1:], atol=1e-9)


def test_lwlr_weights_follow_eq24():
    # With tau -> 0 only the evaluation point carries weight: the centred output is the centre sample.
    rng = np.random.default_rng(2)
    f = LWLR(window=5, tau_s=1e-6, centred=True)
    x = rng.normal(0, 1, (10, 3))
    out = [f.update(T0 + i * DT, p) for i, p in enumerate(x)]
    np.testing.assert_allclose(out[-1], x[-3], atol=1e-9)


# ---- One Euro ---------------------------------------------------------------------------------------------------


def test_one_euro_with_beta_zero_is_the_exponential_filter_of_casiez():
    f = OneEuro(min_cutoff_hz=1.0, beta=0.0, d_cutoff_hz=1.0)
    te = DT * 1e-6
    alpha = 1.0 / (1.0 + (1.0 / (2 * np.pi * 1.0)) / te)
    y = np.zeros(3)
    f.update(T0, y)
    step = np.array([10.0, 0.0, 0.0])
    expected = y.copy()
    for i in range(1, 50):
        out = f.update(T0 + i * DT, step)
        expected = expected + alpha * (step - expected)
        np.testing.assert_allclose(out, expected, rtol=1e-12)


def test_one_euro_opens_its_cutoff_with_speed():
    t, x = ramp(200, v=(300.0, 0.0, 0.0))
    slow = OneEuro(1.0, 0.0, 1.0)
    fast = OneEuro(1.0, 0.05, 1.0)
    lag_slow = x[-1, 0] - [slow.update(int(a), b) for a, b in zip(t, x, strict=True)][-1][0]
    lag_fast = x[-1, 0] - [fast.update(int(a), b) for a, b in zip(t, x, strict=True)][-1][0]
    # a first-order filter trails a ramp by v * tau: 300 mm/s * 0.16 s = 48 mm at 1 Hz; at 1 + 0.05*300 Hz ~3 mm
    assert 40 < lag_slow < 50
    assert 1.5 < lag_fast < 4.5


# ---- spikes ------------------------------------------------------------------------------------------------------


def test_spike_rejector_removes_one_and_two_frame_spikes():
    t, x = ramp(80, v=(50.0, 0.0, 0.0))
    y = x.copy()
    y[30] += (0, 25.0, 0)
    y[50:52] += (0, 0, -20.0)
    f = SpikeRejector()
    out = np.stack([f.update(int(a), b) for a, b in zip(t, y, strict=True)])
    assert f.rejected == 3
    assert np.max(np.linalg.norm(out - x, axis=1)) < 0.5


def test_spike_rejector_accepts_a_lasting_jump():
    t = T0 + DT * np.arange(20)
    x = np.zeros((20, 3))
    x[10:] = (60.0, 0.0, 0.0)  # the hand re-entered 60 mm away
    f = SpikeRejector(max_hold=3)
    out = np.stack([f.update(int(a), b) for a, b in zip(t, x, strict=True)])
    np.testing.assert_allclose(out[14:], x[14:])  # held 3 frames, then followed
    assert np.all(out[10:13, 0] < 1.0)


def test_a_jump_that_passes_after_a_dropped_frame_does_not_carry_the_output_away():
    """After a dropped frame the allowance grows with dt^2 and a 12 mm jump passes; the next good sample then
    misses the prediction its velocity made, but meets the one made before it: that jump was the spike, and the
    output is back on the palm at once (it used to hold the spoilt prediction for three frames, 15-25 mm off)."""
    dt = 16_667  # 60 fps
    t = T0 + dt * np.arange(40)
    t = np.delete(t, 20)  # frame 20 dropped: a 33 ms interval
    x = np.tile([0.0, 200.0, 0.0], (len(t), 1))
    y = x.copy()
    y[20] += (12.0, 0.0, 0.0)  # the first sample after the drop, 12 mm off for one frame
    f = SpikeRejector()
    out = np.stack([f.update(int(a), b) for a, b in zip(t, y, strict=True)])
    assert f.rejected >= 1  # seen and counted, if only at the next sample
    assert np.max(np.linalg.norm(out[21:] - x[21:], axis=1)) < 0.5


@pytest.mark.parametrize("fps", [60.0, 90.0])
def test_the_default_chain_meets_the_goals_with_the_tracker_artifacts(fps):
    """The evaluation's own reaches (seeds 0-4) with single-frame jumps, timestamp jitter and dropped frames,
    at the Leap's two slowest modes, where the allowance after a dropped frame is widest: at rest <= 2 mm/s,
    lag <= 10 ms, settle p95 <= 1 mm (benchmarks/signal.GOALS), averaged over the five paths as the bench does."""
    from palmpick.benchmarks.signal import EVAL_SEEDS, GOALS, with_artifacts

    figs = []
    rejected = 0
    for seed in EVAL_SEEDS:
        p = with_artifacts(reach_path(seed, fps=fps), seed)
        chain = FilterChain()
        figs.append(figures(p, chain.run(p.t_us, p.measured)))
        rejected += chain.stages[0].rejected
    rest = float(np.mean([f.rest_mm_per_s for f in figs]))
    lag = float(np.mean([f.lag_ms for f in figs]))
    p95 = float(np.mean([f.settle_p95_mm for f in figs]))
    print(
        f"{fps:g} fps: rest {rest:.2f} mm/s, lag {lag:.1f} ms, settle p95 {p95:.2f} mm, {rejected} held back"
    )
    assert rejected > 0  # the jumps were there
    assert rest <= GOALS["filter_rest_mm_per_s_max"]
    assert lag <= GOALS["filter_lag_ms_max"]
    assert p95 <= GOALS["filter_settle_p95_mm_max"]


# ---- bad input changes nothing -----------------------------------------------------------------------------------


@pytest.mark.parametrize("make", [DeadZone, LWLR, OneEuro, SpikeRejector, FilterChain])
def test_bad_samples_raise_and_change_nothing(make):
    rng = np.random.default_rng(3)
    x = 200 + rng.normal(0, 1, (30, 3))
    a, b = make(), make()
    for i in range(30):
        if i == 15:
            for bad_t, bad_x in [
                (T0 + i * DT, (np.nan, 1, 2)),
                (T0 + i * DT, (1, 2)),
                (T0 + (i - 1) * DT, x[i]),
                (T0 + i * DT, (np.inf, 0, 0)),
                (T0 + i * DT, "abc"),
            ]:
                with pytest.raises(SignalError):
                    a.update(bad_t, bad_x)
        np.testing.assert_array_equal(a.update(T0 + i * DT, x[i]), b.update(T0 + i * DT, x[i]))


def test_reset_forgets_everything():
    f = FilterChain()
    t, x = ramp(40)
    first = [f.update(int(a), b) for a, b in zip(t, x, strict=True)]
    f.reset()
    again = [f.update(int(a), b) for a, b in zip(t, x, strict=True)]
    np.testing.assert_array_equal(np.stack(first), np.stack(again))


def test_chain_restarts_after_a_gap():
    f = FilterChain()
    for i in range(50):
        f.update(T0 + i * DT, (0.0, 200.0, 0.0))
    out = f.update(T0 + 50 * DT + 400_000, (80.0, 150.0, 30.0))  # the hand came back 0.4 s later elsewhere
    np.testing.assert_array_equal(out, (80.0, 150.0, 30.0))


# ---- the targets on generated data -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def paths():
    return [reach_path(seed) for seed in range(3)]


def test_default_chain_meets_the_targets_and_beats_the_papers_lwlr(paths):
    for p in paths:
        ours = figures(p, FilterChain().run(p.t_us, p.measured))
        paper = figures(p, FilterChain(FilterConfig(stages=("deadzone", "lwlr"))).run(p.t_us, p.measured))
        assert ours.rest_mm_per_s <= 6.0, ours
        assert ours.lag_ms <= 20.0, ours
        assert ours.settle_error_mm <= 2.0, ours
        # the paper's centred 11-frame LWLR at 110 fps: ~45 ms late (5 frames) and 10-20 mm/s at rest
        assert 40.0 <= paper.lag_ms <= 50.0, paper
        assert 10.0 <= paper.rest_mm_per_s <= 20.0, paper
        assert ours.rest_mm_per_s < paper.rest_mm_per_s and ours.lag_ms < paper.lag_ms


def test_default_chain_keeps_the_targets_with_spikes_in_the_data():
    p = reach_path(7, spikes_per_s=1.0, spike_mm=30.0)
    f = figures(p, FilterChain().run(p.t_us, p.measured))
    assert f.rest_mm_per_s <= 6.0 and f.lag_ms <= 20.0 and f.settle_error_mm <= 2.0, f
    without = figures(p, FilterChain(FilterConfig(stages=("one_euro", "deadzone"))).run(p.t_us, p.measured))
    assert without.rest_mm_per_s > f.rest_mm_per_s  # the spikes cost the chain without rejection


@settings(max_examples=25, deadline=None)
@given(st.floats(1.0, 400.0), st.floats(-400.0, 400.0), st.floats(-400.0, 400.0))
def test_chain_converges_to_a_still_palm(x, y, z):
    f = FilterChain()
    out = None
    for i in range(300):
        out = f.update(T0 + i * DT, (x, y, z))
    assert np.allclose(out, (x, y, z), atol=1e-6)


# ---- config ------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "raw, field",
    [
        ({"one_euro": {"beta": -1}}, "filter.one_euro.beta"),
        ({"one_euro": {"min_cutoff_hz": 0}}, "filter.one_euro.min_cutoff_hz"),
        ({"stages": ["one_euro", "kalman"]}, "filter.stages[1]"),
        ({"stages": "one_euro"}, "filter.stages"),
        ({"lwlr": {"window": 10}}, "filter.lwlr.window"),
        ({"deadzone": {"widths_mm": [1, 2]}}, "filter.deadzone.widths_mm"),
        ({"deadzone": {"widths_mm": [1, -2, 1]}}, "filter.deadzone.widths_mm"),
        ({"spikes": {"max_hold": 1.5}}, "filter.spikes.max_hold"),
        ({"max_gap_s": "soon"}, "filter.max_gap_s"),
        ({"smoothing": 3}, "filter"),
        ({"one_euro": {"bta": 0.1}}, "filter.one_euro"),
    ],
)
def test_filter_config_errors_name_the_field(raw, field):
    with pytest.raises(ConfigError) as exc:
        FilterConfig.from_dict(raw)
    assert exc.value.field == field


def test_filter_config_from_the_paper_toml(config):
    assert config.filter.stages == ("spikes", "one_euro", "deadzone")
    assert config.filter.deadzone.widths_mm == (2.0, 1.9, 1.4)
    assert config.filter.one_euro == OneEuroConfig(0.2, 0.08, 1.0)
    assert config.filter.one_euro == OneEuroConfig()  # the dataclass defaults are the tuned values too
    assert config.filter.lwlr.window == 11 and config.filter.lwlr.centred
