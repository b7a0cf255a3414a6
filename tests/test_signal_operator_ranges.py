"""The trigger evaluation's operator ranges are the human data they cite, not the detector's limits."""

from __future__ import annotations

import numpy as np
import pytest

from palmpick.benchmarks.operator_ranges import (
    RANGES,
    TABLE4_DOUBLE_TAP_MS,
    measure_real_taps,
    palm_speeds,
    strokes,
)
from palmpick.hand.sources.replay import read_recording

try:
    from tests.hand_fixtures import data_file
except ImportError:  # pragma: no cover
    from hand_fixtures import data_file

FINGER_TAP = "leapjs-plugins/decoded/finger-tap-54fps.json"


def test_the_double_tap_duration_is_table_4s():
    assert len(TABLE4_DOUBLE_TAP_MS) == 20
    assert round(np.mean(TABLE4_DOUBLE_TAP_MS)) == 332  # the paper's printed average
    assert RANGES.double_tap_ms == (min(TABLE4_DOUBLE_TAP_MS), max(TABLE4_DOUBLE_TAP_MS))


def test_depths_strokes_and_followers_are_measured_on_the_real_taps():
    taps = measure_real_taps(list(read_recording(data_file(FINGER_TAP))))
    assert len(taps) == 2
    depths = sorted(t["depth_mm"] for t in taps)
    assert RANGES.depth_mm == pytest.approx(depths, abs=0.05)
    ratios = sorted(t["up_s"] / t["down_s"] for t in taps)
    assert RANGES.up_over_down == pytest.approx(ratios, abs=0.01)
    ulnar = [f for t in taps for f in t["follow"][3:]]  # ring, pinky
    radial = [f for t in taps for f in t["follow"][:2]]  # thumb, index
    assert RANGES.neighbour_follow == pytest.approx((min(ulnar), max(ulnar)), abs=0.01)
    assert RANGES.far_follow == pytest.approx((min(radial), max(radial)), abs=0.01)


def test_the_palm_drift_is_the_recordings():
    s = palm_speeds(list(read_recording(data_file(FINGER_TAP))))
    assert RANGES.palm_drift_mm_s[1] == pytest.approx(np.percentile(s, 90), abs=1.0)


def test_drawn_double_taps_last_as_long_as_table_4s():
    rng = np.random.default_rng(0)
    draws = [strokes(rng) for _ in range(500)]
    total = np.array([2 * (d["down_s"] + d["up_s"]) + d["pause_s"] for d in draws]) * 1e3
    assert total.min() >= 312 - 1e-6 and total.max() <= 367 + 1e-6
    gaps = np.array([d["gap_s"] for d in draws])
    # the gaps follow from the durations: 0.14-0.21 s, not the detector's 0.08-0.40 s window
    print(f"gaps {gaps.min():.3f}-{gaps.max():.3f} s, down {min(d['down_s'] for d in draws):.3f} s")
    assert 0.13 <= gaps.min() and gaps.max() <= 0.22


def test_the_real_double_tap_is_spliced_no_slower_than_table_4s_longest():
    # its two lowest points lie inside the gesture, which took at most 367 ms (Table 4)
    assert max(RANGES.splice_gaps_s) <= max(TABLE4_DOUBLE_TAP_MS) / 1e3
    assert min(RANGES.splice_gaps_s) > 0
