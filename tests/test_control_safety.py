"""Safety gate: limits, speed bound, holds, keep-out, stop; and the property test over hostile streams."""

from __future__ import annotations

import contextlib
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from palmpick.arm import motion
from palmpick.control.keepout import KeepOut
from palmpick.control.safety import SafetyGate
from palmpick.control.safety_config import KeepOutBox, SafetyConfig
from palmpick.errors import ConfigError
from palmpick.hand.frame import Hand, InteractionBox
from palmpick.mapping import Mapper
from tests import hostile_streams as hs

READY = np.array([90.0, 63.16, -115.36, 52.21])
BOX = InteractionBox(center=(0.0, 200.0, 0.0), size=(235.247, 235.247, 147.751))


def gate(config, **over) -> SafetyGate:
    cfg = config.safety if not over else SafetyConfig.from_dict({**_raw(config), **over})
    g = SafetyGate(config.arm, cfg)
    g.reset(READY)
    return g


def _raw(config):
    return dict(config.raw["safety"])


def hand(palm=(0.0, 200.0, 0.0), confidence=1.0) -> Hand:
    return Hand(1, "right", confidence, palm, None, (0, -1, 0), None, 0.0, 0.0)


def test_the_ready_pose_used_here_is_the_box_centre_reached_with_the_gripper_level(config):
    # READY is the loop's ready pose to 0.01 deg: frame {4} at the box centre's mapping (2.8.2: theta 90 deg,
    # r 0.34 m, z 0.09 m) with the gripper level (eq. 22: theta4 = |theta3| - theta2)
    from palmpick.arm.kinematics import fk

    np.testing.assert_allclose(fk(config.arm, READY), [0.0, 0.34, 0.09], atol=5e-4)
    assert READY[3] == pytest.approx(abs(READY[2]) - READY[1], abs=0.02)


def test_paper_config_has_the_keepout_volumes(config):
    names = [b.name for b in config.safety.keepout]
    assert names == ["pedestal", "basket"]
    assert config.safety.ground_z_m == pytest.approx(-0.40)


def test_config_errors_name_the_field(config):
    with pytest.raises(ConfigError, match=r"safety.moving_speed_deg_s"):
        SafetyConfig.from_dict({"moving_speed_deg_s": -3})
    with pytest.raises(ConfigError, match=r"safety.keepout\[0\].max_m"):
        SafetyConfig.from_dict({"keepout": [{"name": "a", "min_m": [0, 0, 0], "max_m": [1, -1, 1]}]})
    with pytest.raises(ConfigError, match=r"safety: unknown keys \['speed'\]"):
        SafetyConfig.from_dict({"speed": 1})


def test_step_is_bounded_by_moving_speed_over_dt(config):
    g = gate(config)
    target = READY + np.array([30.0, 0, 0, 0])
    cmd = g.step(target, 0.01)
    # 60 deg/s (configured; below the MX-28's 330 deg/s) over 10 ms = 0.6 deg
    assert cmd.joints_deg[0] == pytest.approx(90.6)
    assert cmd.limited and not cmd.held


def test_servo_top_speed_caps_a_faster_setting(config):
    g = gate(config)
    g.set_moving_speed(1000.0)
    cmd = g.step(READY + np.array([0, 0, 0, 60.0]), 0.01)
    # AX-12A: 59 rpm = 354 deg/s -> 3.54 deg in 10 ms
    assert cmd.joints_deg[3] - READY[3] == pytest.approx(3.54)


def test_gap_after_lost_frames_never_jumps(config):
    g = gate(config)
    cmd = g.step(READY + np.array([40.0, 0, 0, 0]), 5.0)  # 5 s without frames
    # bounded as if max_step_dt_s = 50 ms had passed: 3 deg, not 40
    assert cmd.joints_deg[0] - READY[0] == pytest.approx(3.0)


def test_non_finite_or_missing_target_holds_the_last_command(config):
    g = gate(config)
    for bad, why in ((None, "hand_lost"), ([np.nan, 1, 2, 3], "bad_target"), ([1.0, 2.0], "bad_target")):
        cmd = g.step(bad, 0.01, reason=why if bad is None else None)
        assert cmd.held and cmd.reason == why
        assert cmd.joints_deg == pytest.approx(tuple(READY))


def test_target_outside_the_joint_limits_is_refused(config):
    g = gate(config)
    cmd = g.step([90.0, 63.0, 10.0, 0.0], 0.01)  # elbow limit is 0 (eq. 21)
    assert cmd.held and cmd.reason == "joint_limit"


def test_targets_at_a_limit_are_kept_inside_by_the_margin(config):
    g = gate(config)
    g.reset([90.0, 90.0, -1.0, 0.0])
    cmd = g.step([90.0, 90.0, 0.0, 0.0], 1.0)  # zero mode: the elbow exactly at its limit
    assert cmd.joints_deg[2] == pytest.approx(-0.5)  # limit_margin_deg


def test_keepout_target_in_the_basket_is_refused(config):
    g = gate(config)
    # waist 10 deg, the gripper pitched 60 deg down: frame {4} at r = 0.254 m, z = -0.229 m, in the basket
    from palmpick.arm.kinematics import fk

    q = [10.0, 5.0, -100.0, 35.0]
    assert fk(config.arm, q)[2] == pytest.approx(-0.229, abs=1e-3)
    cmd = g.step(q, 0.01)
    assert cmd.held and cmd.reason == "keepout:basket"


def test_keepout_ground_and_custom_box(config):
    raw = _raw(config)
    raw["keepout"] = [
        *raw["keepout"],
        {"name": "post", "min_m": [-0.05, 0.30, -0.4], "max_m": [0.05, 0.40, 0.4]},
    ]
    ko = KeepOut(config.arm, SafetyConfig.from_dict(raw))
    assert ko.violation(READY) == "post"  # the ready pose reaches r = 0.34 m at waist 90 deg
    assert ko.violation([40.0, 63.16, -115.36, 52.21]) is None
    low = dict(_raw(config), ground_z_m=-0.05)
    assert KeepOut(config.arm, SafetyConfig.from_dict(low)).violation([90.0, 10.0, -120.0, 110.0]) == "ground"


def test_keepout_points_follow_fk(config):
    from palmpick.arm.kinematics import fk

    ko = KeepOut(config.arm, config.safety)
    for q in ([90, 63, -115, 52], [20, 30, -60, 30], [150, 120, -10, -110]):
        pts = ko.points(q)
        # the last point of the a3 segment is frame {4}; the chain starts at the shoulder (0, 0, d1)
        assert np.min(np.linalg.norm(pts - fk(config.arm, q), axis=1)) < 1e-9
        assert np.allclose(pts[0], [0, 0, config.arm.d1])


def test_motion_through_a_box_is_refused_even_if_both_ends_are_clear(config):
    raw = _raw(config)
    raw["keepout"] = [{"name": "wall", "min_m": [-0.02, 0.2, -0.4], "max_m": [0.02, 0.5, 0.5]}]
    cfg = SafetyConfig.from_dict({**raw, "max_step_dt_s": 1.0, "moving_speed_deg_s": 1000})
    g = SafetyGate(config.arm, cfg)
    g.reset([60.0, 63.16, -115.36, 52.21])
    cmd = g.step([120.0, 63.16, -115.36, 52.21], 1.0)  # sweeps through waist 90 deg
    assert cmd.held and cmd.reason == "keepout:wall"


def test_emergency_stop_latches(config):
    g = gate(config)
    g.emergency_stop(READY)
    assert g.step(READY + 5, 0.01).reason == "stopped"
    assert g.pick_refusal(False, True, READY) == "stopped"
    g.release_stop(READY)
    assert not g.step(READY + 5, 0.01).held


def test_hand_rules(config):
    g = gate(config)
    assert g.hand_hold_reason(None, BOX) == "hand_lost"
    assert g.hand_hold_reason(hand(confidence=0.05), BOX) == "low_confidence"
    assert g.hand_hold_reason(hand(palm=(0.0, 200.0, math.nan)), BOX) == "bad_frame"
    # the box's half-width is 117.6 mm; the margin 30 mm
    assert g.hand_hold_reason(hand(palm=(140.0, 200.0, 0.0)), BOX) is None
    assert g.hand_hold_reason(hand(palm=(150.0, 200.0, 0.0)), BOX) == "out_of_box"
    assert g.hand_hold_reason(hand(), BOX) is None


def test_the_hand_margin_is_the_one_hold_margin_outside_the_box(config):
    # the palm 45 mm beyond the box's right face (half-width 117.6 mm): held at the paper's 30 mm margin,
    # steering at a 60 mm one; a diagonal 25 mm out on two axes (35 mm away) still steers, per axis
    out = hand(palm=(117.6 + 45.0, 200.0, 0.0))
    assert gate(config).hand_hold_reason(out, BOX) == "out_of_box"
    assert gate(config, hand_margin_mm=60.0).hand_hold_reason(out, BOX) is None
    diagonal = hand(palm=(117.6 + 25.0, 200.0 + 117.6 + 25.0, 0.0))
    assert gate(config).hand_hold_reason(diagonal, BOX) is None


def test_pick_refusals(config):
    g = gate(config)
    assert g.pick_refusal(True, True, READY) == "pick_running"
    assert g.pick_refusal(False, False, READY) == "cannot_pick"
    assert g.pick_refusal(False, True, READY + np.array([5.0, 0, 0, 0])) == "far_from_target"
    assert g.pick_refusal(False, True, READY + np.array([1.0, 0, 0, 0])) is None


# -- the property: hostile streams never give a command outside the limits, too fast or into a volume --


def _targets(config, frames):
    """The gate's inputs for a stream of frames, as the loop would make them: a palm in the box -> eq. 28 ->
    IK (the nearest solution to the last one); no hand or an unsure one -> None; a NaN palm -> a NaN target;
    a palm far out of the box -> a target beyond the elbow's limit (garbage the gate must refuse). The time
    step is the device clock's (it may stall or step back); a host gap passes as a long step."""
    from palmpick.arm.selection import solve

    mapper, prev, last_dev = Mapper(config.mapping), READY.copy(), 0.0
    out = []
    for f in frames:
        dt, last_dev = f.device_s - last_dev, f.device_s
        if f.palm is None or f.confidence < config.safety.min_confidence:
            out.append((None, dt))
        elif not all(math.isfinite(c) for c in f.palm):
            out.append(([f.palm[0], f.palm[1], f.palm[2], 0.0], dt))
        elif np.any(np.abs(np.asarray(f.palm) - hs.BOX_CENTRE) > hs.BOX_HALF * 1.5):
            out.append(([90.0, 90.0, 20.0, 0.0], dt))  # elbow above 0 (eq. 21)
        else:
            q = solve(config.arm, mapper.map(f.palm).target_m, prev).joints_deg
            if q is not None:
                prev = np.asarray(q)
            out.append((None if q is None else list(q), dt))
    return out


def test_property_hostile_streams_move_the_arm_inside_every_bound(config, record_property):
    from palmpick.arm.kinematics import fk

    lim = config.arm.limits_deg
    lo, hi = lim[:, 0] + config.safety.limit_margin_deg, lim[:, 1] - config.safety.limit_margin_deg
    tally = hs.MoveTally()

    held_by_volume = [0]
    mapper = Mapper(config.mapping)

    @settings(
        max_examples=40,
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=[HealthCheck.too_slow],
    )
    @given(
        segments=hs.streams,
        speed=st.floats(5.0, 1000.0),
        start=hs.inside,
        post=st.one_of(st.none(), hs.inside),
    )
    def run(segments, speed, start, post):
        g = SafetyGate(config.arm, config.safety)
        g.set_moving_speed(speed)
        g.reset(READY)
        if post is not None:  # a run-time box in the working region (the operator's), unless the arm is in it
            c = np.asarray(mapper.map(hs.BOX_CENTRE + np.asarray(post) * hs.BOX_HALF).target_m)
            with contextlib.suppress(ValueError):
                g.add_keepout(KeepOutBox("post", tuple(c - 0.05), tuple(c + 0.05)), READY)
        vmax = np.minimum(config.arm.max_speed_deg_s, speed)
        prev = READY.copy()
        for target, dt in _targets(config, hs.expand(segments, start)):
            cmd = g.step(target, dt, reason="hand_lost" if target is None else None)
            q = np.asarray(cmd.joints_deg)
            # the invariants, at every step
            assert np.all(np.isfinite(q))
            assert np.all(q >= lo - 1e-9) and np.all(q <= hi + 1e-9), (
                f"{q} outside the limits less the margin"
            )
            allowed = vmax * (min(dt, config.safety.max_step_dt_s) if dt > 0 else 0.0)
            assert np.all(np.abs(q - prev) <= allowed + 1e-9), f"step {q - prev} beyond {allowed} (dt {dt})"
            assert cmd.speed_deg_s <= float(np.max(vmax)) + 1e-9
            assert g.keepout.motion_violation(prev, q, cmd.speed_deg_s) is None, (
                f"{prev} -> {q} enters a volume"
            )
            # could this step move the arm: a reachable target inside the limits and out of every volume, time
            # advancing, more than 1 mm (frame {4}) from where the arm is
            could = (
                target is not None
                and all(math.isfinite(x) for x in target)
                and bool(np.all(np.asarray(target) >= lim[:, 0]) and np.all(np.asarray(target) <= lim[:, 1]))
                and dt > 0
                and float(np.linalg.norm(fk(config.arm, target) - fk(config.arm, prev))) > 1e-3
                and g.keepout.violation(target) is None
            )
            if could and cmd.reason and cmd.reason.startswith("keepout:"):
                # a hold in force, if true: the bounded step toward the target would enter a volume
                step = prev + np.clip(np.clip(target, lo, hi) - prev, -allowed, allowed)
                assert g.keepout.motion_violation(prev, step, cmd.speed_deg_s) is not None, cmd
                held_by_volume[0] += 1
                could = False
            tally.add(could, bool(np.max(np.abs(q - prev)) > 0))
            prev = q

    run()
    text = tally.report(record_property, "gate")
    record_property("gate_held_by_a_volume", held_by_volume[0])
    print(f"gate: {held_by_volume[0]} steps held short of a keep-out volume")
    assert tally.eligible >= 1000, f"the streams gave too few steps that could move the arm: {text}"
    assert tally.fraction >= 0.8, text
    assert held_by_volume[0] > 0, (
        "no stream drove the arm at a keep-out volume: the keep-out check went untested"
    )


def test_compiled_keepout_agrees_with_the_sampled_points(config):
    ko = KeepOut(config.arm, config.safety)
    rng = np.random.default_rng(3)
    lim = config.arm.limits_deg
    poses = rng.uniform(lim[:, 0], lim[:, 1], size=(400, 4))
    pts = ko.points(poses)  # (K, M, 3), numpy
    lo, hi = ko._lo, ko._hi
    ref = []
    for p in pts:
        if np.any(p[:, 2] < ko.ground_z + ko.radius):
            ref.append("ground")
            continue
        inside = np.all((p[:, None, :] > lo) & (p[:, None, :] < hi), axis=2).any(axis=0)
        ref.append(ko.names[int(np.argmax(inside))] if inside.any() else None)
    got = ko.violations(poses)
    assert got == ref
    assert {"basket", "pedestal", None} <= set(got)  # the sample exercises several outcomes


def test_motion_path_is_the_synchronised_servo_path(config):
    ko = KeepOut(config.arm, config.safety)
    a, b = np.array([60.0, 63.0, -115.0, 52.0]), np.array([120.0, 63.0, -100.0, 52.0])
    path = ko.motion_poses(a, b, 60.0)
    assert np.allclose(path[0], a) and np.allclose(path[-1], b)
    assert np.max(np.abs(np.diff(path, axis=0))) <= 2.0 + 1e-9
    # physics: the waist (60 deg at 60 deg/s) is the slowest joint, T = 1 s; the elbow gets 15 deg / 1 s.
    # The MX-28's register unit is 0.114 rpm = 0.684 deg/s: 87.7 -> 88 units and 21.9 -> 22 units, still 4:1
    unit = 0.114 * 6.0
    assert motion.servo_speeds(config.arm, a, b, 60.0)[[0, 2]] == pytest.approx([88 * unit, 22 * unit])
    # so the joints arrive together and the path is the straight line a + s (b - a) in joint space: where the
    # waist passes 90 deg the elbow is half-way (-107.5 deg), not already at -100 as equal speeds would put it
    s = (path[:, 0] - a[0]) / (b[0] - a[0])
    np.testing.assert_allclose(path, a + s[:, None] * (b - a), atol=1e-9)
