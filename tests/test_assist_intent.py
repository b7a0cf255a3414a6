"""The assist's maths: policy blending (Dragan & Srinivasa 2013) and the intent from the target's heading
(docs/assist.md "Intent"), on seeded layouts of fruit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from palmpick.assist.config import AssistConfig
from palmpick.assist.intent import IntentEstimator, blend, heading_score, moving_away
from palmpick.errors import ConfigError

CFG = AssistConfig()


def test_blend_is_the_convex_combination_and_never_leaves_the_segment():
    hand, fruit = np.array([0.1, 0.3, 0.0]), np.array([0.2, 0.25, 0.1])
    assert np.allclose(blend(hand, fruit, 0.0), hand)
    assert np.allclose(blend(hand, fruit, 1.0), fruit)
    assert np.allclose(blend(hand, fruit, 0.3), 0.7 * hand + 0.3 * fruit)
    assert np.allclose(blend(hand, fruit, 1.7), fruit) and np.allclose(blend(hand, fruit, -2), hand)


def test_heading_score_cone_range_capture_and_a_still_hand():
    t = np.zeros(3)
    fruit = np.array([0.2, 0.0, 0.0])
    v = np.array([0.3, 0.0, 0.0])
    straight = heading_score(t, v, fruit, CFG)
    span = CFG.range_m - CFG.capture_m
    assert straight == pytest.approx(1.0 - (0.2 - CFG.capture_m) / span)  # on the axis: the distance term
    half = math.radians(CFG.cone_half_angle_deg / 2)  # half-way to the cone's edge: half the angle term
    v_half = 0.3 * np.array([math.cos(half), math.sin(half), 0.0])
    assert heading_score(t, v_half, fruit, CFG) == pytest.approx(0.5 * straight)
    edge = math.radians(CFG.cone_half_angle_deg + 1)
    assert heading_score(t, 0.3 * np.array([math.cos(edge), math.sin(edge), 0.0]), fruit, CFG) == 0.0
    assert heading_score(t, v, np.array([CFG.range_m + 0.01, 0, 0]), CFG) == 0.0  # out of range
    assert heading_score(t, np.zeros(3), fruit, CFG) is None  # a still hand says nothing
    assert heading_score(t, np.zeros(3), np.array([CFG.capture_m * 0.9, 0, 0]), CFG) == 1.0  # captured


def test_the_estimator_finds_the_fruit_a_noisy_reach_heads_for_and_grows_sure(record_property):
    """Seeded: 12 fruit 0.11 m apart or more; a reach from 0.25 m away at 0.4 m/s toward one of them with
    the heading disturbed by 5 deg (sd) per frame names that fruit by three quarters of the reach (a neighbour nearer along the way may win before)."""
    rng = np.random.default_rng(7)
    hits = trials = 0
    for _ in range(20):
        fruit: list[np.ndarray] = []
        while len(fruit) < 12:
            p = rng.uniform([0.0, 0.2, -0.1], [0.4, 0.45, 0.25])
            if all(np.linalg.norm(p - q) >= 0.11 for q in fruit):
                fruit.append(p)
        k = int(rng.integers(12))
        d = rng.normal(size=3)
        start = fruit[k] + 0.25 * d / np.linalg.norm(d)
        est = IntentEstimator(CFG)
        pairs = [(i + 1, p) for i, p in enumerate(fruit)]
        dt, speed = 1 / 110, 0.4
        pos, meant, confs = start.copy(), None, []
        for step in range(int(0.1875 / speed / dt)):  # three quarters of the 0.25 m reach
            u = fruit[k] - pos
            u /= np.linalg.norm(u)
            v = speed * u + speed * math.radians(5) * rng.normal(size=3)
            pos = pos + v * dt
            meant, c = est.update(pos, v, step * dt, pairs)
            confs.append(c)
        trials += 1
        hits += meant == k + 1
        if meant == k + 1:
            assert confs[-1] > confs[len(confs) // 4]  # nearer and held longer: surer
    record_property("intent_hits", f"{hits}/{trials}")
    print(f"the meant fruit named in {hits} of {trials} reaches by three quarters")
    assert hits >= 18


def test_moving_away_by_distance_or_heading_and_not_for_sway():
    fruit = np.array([0.2, 0.0, 0.0])
    assert moving_away(np.array([0.1, 0, 0]), np.zeros(3), fruit, 0.1, CFG) is None
    assert "farther" in moving_away(
        np.array([0.1 - CFG.cancel_m - 0.005, 0, 0]), np.zeros(3), fruit, 0.1, CFG
    )
    back = np.array([-0.2, 0.0, 0.0])  # 180 deg off the fruit, fast
    assert "heading away" in moving_away(np.array([0.1, 0, 0]), back, fruit, 0.08, CFG)  # 20 mm past
    # the same heading a few millimetres past its nearest (a tap's palm motion) is not leaving yet
    assert moving_away(np.array([0.1, 0, 0]), back, fruit, 0.095, CFG) is None
    sway = np.array([-0.01, 0.0, 0.0])  # Table 3's sway, well under min_speed
    assert moving_away(np.array([0.1, 0, 0]), sway, fruit, 0.1, CFG) is None


def test_the_tuning_is_checked_with_the_key_named():
    assert AssistConfig.from_dict({"cone_half_angle_deg": 30, "standoff_m": 0.05}).cone_half_angle_deg == 30
    for bad, key in [
        ({"cone_half_angle_deg": 0}, "cone_half_angle_deg"),
        ({"cancel_angle_deg": 45}, "cancel_angle_deg"),
        ({"arrive_m": math.nan}, "arrive_m"),
        ({"scene_hz": "fast"}, "scene_hz"),
    ]:
        with pytest.raises(ConfigError, match=key):
            AssistConfig.from_dict(bad)
