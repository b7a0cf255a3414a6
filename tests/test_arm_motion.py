"""The synchronised motion model (arm/motion.py): each joint's speed is its distance over the slowest joint's
time, no joint above its bound, all arriving together on the straight line in joint space; the register's
rounding and the servos' no-load speeds as the e-manual gives them."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from palmpick.arm import motion

joint = st.floats(-140.0, 140.0)
pose = st.tuples(joint, joint, joint, joint).map(np.array)


@settings(max_examples=100, deadline=None, derandomize=True, database=None)
@given(a=pose, b=pose, speed=st.floats(1.0, 1000.0))
def test_synchronised_speeds_are_the_distance_over_the_slowest_joints_time(arm, a, b, speed):
    bound = motion.speed_bounds(arm, speed)
    assert np.all(bound <= arm.max_speed_deg_s) and np.all(bound <= speed)
    v = motion.synchronised_speeds(a, b, bound)
    d = np.abs(b - a)
    t = float(np.max(d / bound))  # the slowest joint's time at its bound
    assert np.all(v <= bound * (1 + 1e-12))
    if t > 0:
        np.testing.assert_allclose(v, d / t, rtol=1e-12)
        # so every joint arrives at t, and halfway through time every joint is halfway there
        assert motion.move_time(a, b, v) == pytest.approx(t)
        np.testing.assert_allclose(motion.positions(a, b, v, t / 2), (a + b) / 2, atol=1e-9)


@settings(max_examples=100, deadline=None, derandomize=True, database=None)
@given(a=pose, b=pose, speed=st.floats(1.0, 1000.0))
def test_the_servos_run_the_speeds_the_register_can_hold(arm, a, b, speed):
    ideal = motion.synchronised_speeds(a, b, motion.speed_bounds(arm, speed))
    run = motion.servo_speeds(arm, a, b, speed)
    unit = np.array([j.servo.speed_unit_rpm * 6.0 for j in arm.joints])  # MX-28 0.684, AX-12A 0.666 deg/s
    assert np.all(run <= arm.max_speed_deg_s + 1e-9)
    assert np.all(run >= unit - 1e-9)  # never the 0 that would mean "no speed control"
    # rounded to the nearest unit, or raised to the 1-unit floor
    assert np.all((np.abs(run - ideal) <= unit / 2 + 1e-9) | ((ideal < unit) & np.isclose(run, unit)))


@settings(max_examples=100, deadline=None, derandomize=True, database=None)
@given(a=pose, b=pose, speed=st.floats(1.0, 1000.0), step=st.floats(0.2, 5.0))
def test_the_path_ends_where_it_should_and_steps_no_further_than_asked(arm, a, b, speed, step):
    p = motion.path(a, b, motion.servo_speeds(arm, a, b, speed), step)
    np.testing.assert_allclose(p[0], a)
    np.testing.assert_allclose(p[-1], b)
    assert np.max(np.abs(np.diff(p, axis=0))) <= step + 1e-9
    # each joint moves monotonically from its start to its goal
    d = np.sign(b - a)
    assert np.all(np.diff(p, axis=0) * d >= -1e-9)


def test_a_joint_with_nothing_to_do_stays_and_the_others_share_the_time(arm):
    a = np.array([90.0, 90.0, -60.0, 0.0])
    b = np.array([90.0, 60.0, -60.0, 20.0])
    v = motion.synchronised_speeds(a, b, motion.speed_bounds(arm, 60.0))
    # the shoulder's 30 deg at 60 deg/s take 0.5 s; the wrist's 20 deg in 0.5 s is 40 deg/s
    np.testing.assert_allclose(v, [0.0, 60.0, 0.0, 40.0])
    assert np.all(motion.path(a, b, v, 1.0)[:, [0, 2]] == a[[0, 2]])


def test_a_speed_above_a_servos_top_is_bounded_by_that_servo(arm):
    # MX-28 55 rpm = 330 deg/s, AX-12A 59 rpm = 354 deg/s (e-manual): at 1000 deg/s asked, a move that is
    # all wrist runs at 354, one that is all waist at 330; mixed, the slower joint sets the time
    bound = motion.speed_bounds(arm, 1000.0)
    np.testing.assert_allclose(bound, [330.0, 330.0, 330.0, 354.0])
    a = np.zeros(4)
    b = np.array([33.0, 0.0, 0.0, 35.4])
    v = motion.synchronised_speeds(a, b, bound)
    np.testing.assert_allclose(v, [330.0, 0.0, 0.0, 354.0])  # both take 0.1 s
    b2 = np.array([33.0, 0.0, 0.0, 17.7])
    np.testing.assert_allclose(motion.synchronised_speeds(a, b2, bound), [330.0, 0.0, 0.0, 177.0])
