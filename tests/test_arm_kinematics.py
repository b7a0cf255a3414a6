"""FK (eq. 1), every IK branch (eqs. 6-19), and the four-step choice (2.5, eqs. 20-22)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from palmpick.arm.kinematics import fk, fk_matrix, ik_branches, ik_branches_batch, wrap_deg
from palmpick.arm.selection import REASONS, kernel_params, solve, solve_batch, solve_fast, solve_point
from palmpick.paper import TABLE2

angles = st.floats(-180.0, 180.0, allow_nan=False)


def eq1(arm, q_deg):
    """Eq. (1) exactly as printed: T04 in terms of c1, s1, c234, s234, c23, c2."""
    t1, t2, t3, t4 = np.radians(q_deg)
    c1, s1 = math.cos(t1), math.sin(t1)
    c2, s2 = math.cos(t2), math.sin(t2)
    c23, s23 = math.cos(t2 + t3), math.sin(t2 + t3)
    c234, s234 = math.cos(t2 + t3 + t4), math.sin(t2 + t3 + t4)
    r = arm.a3 * c234 + arm.a2 * c23 + arm.a1 * c2
    return np.array(
        [
            [c234 * c1, -s234 * c1, s1, c1 * r],
            [c234 * s1, -s234 * s1, -c1, s1 * r],
            [s234, c234, 0, arm.a3 * s234 + arm.a2 * s23 + arm.a1 * s2 + arm.d1],
            [0, 0, 0, 1],
        ]
    )


@given(angles, angles, angles, angles)
def test_dh_product_equals_eq1(arm, a, b, c, d):
    q = [a, b, c, d]
    assert np.allclose(fk_matrix(arm, q), eq1(arm, q), atol=1e-12)
    assert np.allclose(fk(arm, q), eq1(arm, q)[:3, 3], atol=1e-12)


def test_table1_as_modified_dh_is_another_arm(arm):
    # Reading Table 1's a_{i-1}/alpha_{i-1} headings as modified D-H moves the twist before joint 1
    # and the link lengths one joint earlier: the zero pose then lies along x0, not up z0.
    q = arm.zero_pose_deg
    T = np.eye(4)
    rows = [(53e-3, 0.0, 90.0), (0.0, 0.2, 0.0), (0.0, 0.179, 0.0), (0.0, 0.14, 0.0)]
    for (d, a, alpha), theta in zip(rows, np.radians(q), strict=True):
        ca, sa, ct, st_ = (
            math.cos(math.radians(alpha)),
            math.sin(math.radians(alpha)),
            math.cos(theta),
            math.sin(theta),
        )
        # modified D-H: Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)
        T = T @ np.array(
            [
                [ct, -st_, 0, a],
                [st_ * ca, ct * ca, -sa, -sa * d],
                [st_ * sa, ct * sa, ca, ca * d],
                [0, 0, 0, 1],
            ]
        )
    straight_up = fk(arm, q)
    assert np.allclose(straight_up, [0, 0, 0.053 + 0.2 + 0.179 + 0.14])
    assert np.linalg.norm(T[:3, 3] - straight_up) > 0.1


@settings(max_examples=300)
@given(angles, angles, angles, st.floats(-90, 90))
def test_fk_of_every_ik_branch_is_the_target(arm, t1, t2, t3, pitch):
    # any posture with gripper pitch theta234 = pitch gives a reachable target of the whole workspace
    q = np.array([t1, t2, t3, pitch - t2 - t3])
    p = fk(arm, q)
    branches = [b for b in ik_branches(arm, p, pitch) if b.joints_deg is not None]
    assert branches, "a reachable target must have a branch"
    for b in branches:
        assert np.linalg.norm(fk(arm, b.joints_deg) - p) < 1e-9
    # the posture that made the target is one of the branches (up to the free waist on the z0 axis)
    if math.hypot(p[0], p[1]) > 1e-6:
        dist = [np.max(np.abs(wrap_deg(b.joints_deg - wrap_deg(q)))) for b in branches]
        assert min(dist) < 1e-4  # acos near theta3 = 0 keeps only ~sqrt(eps) of the angle


def test_batch_branches_equal_scalar_branches(arm):
    rng = np.random.default_rng(3)
    p = rng.uniform([-0.6, -0.6, -0.3], [0.6, 0.6, 0.6], (500, 3))
    batch = ik_branches_batch(arm, p)
    for i in range(len(p)):
        for k, b in enumerate(ik_branches(arm, p[i])):
            if b.joints_deg is None:
                assert np.all(np.isnan(batch[i, k]))
            else:
                assert np.allclose(batch[i, k], b.joints_deg, atol=1e-9)


def working_region_targets(n, seed=0):
    rng = np.random.default_rng(seed)
    th = np.radians(rng.uniform(30, 150, n))
    r = rng.uniform(0.24, 0.44, n)
    z = rng.uniform(-0.09, 0.27, n)
    return np.stack([r * np.cos(th), r * np.sin(th), z], -1)


def test_selected_solutions_obey_eqs_20_to_22(arm):
    targets = working_region_targets(3000)
    solved = 0
    for p in targets:
        res = solve(arm, p)
        if res.joints_deg is None:
            assert res.reason in REASONS[1:7]
            continue
        solved += 1
        t1, t2, t3, t4 = res.joints_deg
        assert 0 <= t2 <= 180  # eq. 20
        assert -150 <= t3 <= 0  # eq. 21
        assert t4 == pytest.approx(abs(t3) - t2, abs=1e-9)  # eq. 22
        assert 0 <= t1 <= 180  # waist range
        assert np.linalg.norm(fk(arm, res.joints_deg) - p) < 1e-9
    # the level-gripper sliver near r = 0.24 m, z ~ 0.05 m is the only hole in the region
    assert solved / len(targets) > 0.99


def test_the_sliver_is_unreachable_and_says_why(arm):
    res = solve(arm, [0.0, 0.24, 0.053])
    assert res.joints_deg is None
    assert res.reason == "interference"  # it would need theta3 < -150 deg
    assert any(r.reason == "interference" and r.joints_deg[2] < -150 for r in res.rejected)


@pytest.mark.parametrize("point", sorted(TABLE2))
def test_table2_optimised_rows(arm, point):
    ref = TABLE2[point]
    res = solve(arm, ref["p"])
    printed = np.array(ref["optimised"])
    if point == "A":
        printed[3] = +37.9  # the printed -37.9 is a slip: eq. 22 gives |theta3| - theta2 = +37.9
    assert np.allclose(res.joints_deg, printed, atol=0.1)


def test_elbow_rotation_a_to_b(arm):
    from palmpick.arm.table2 import compute, elbow_rotation_a_to_b

    e = elbow_rotation_a_to_b(compute(arm))
    assert e["optimised"] == pytest.approx(18.7, abs=0.05)
    assert e["random"] == pytest.approx(121.9, abs=0.05)


def test_printed_slips_are_detected_by_fk(arm):
    from palmpick.arm.table2 import compute

    rows = {r.point: r for r in compute(arm)}
    assert rows["A"].printed_optimised_fk_err_mm > 100  # theta4 printed -37.9
    assert rows["E"].printed_random_fk_err_mm > 100  # theta4 printed 116.4
    assert rows["E"].other[3] == pytest.approx(-116.4, abs=0.1)
    for r in rows.values():
        assert r.printed_optimised_fk_err_mm < 1 or r.point == "A"


def test_smoothness_picks_the_nearest_to_the_previous_state(arm):
    # on the y0 axis behind the base (px < 0, py = 0) the waist can be 180 or 0 (with a reach backwards)
    p = [-0.05, 0.0, 0.30]
    res = solve(arm, p)
    valid = [c for c in res.candidates if np.linalg.norm(fk(arm, c.joints_deg) - p) < 1e-9]
    assert len(valid) >= 2
    near_0 = solve(arm, p, prev_deg=[10, 160, -70, -90])
    near_180 = solve(arm, p, prev_deg=[170, 150, -90, -60])
    assert near_0.joints_deg is not None and near_180.joints_deg is not None
    assert abs(near_0.joints_deg[0]) < 1e-6 and near_180.joints_deg[0] == pytest.approx(180.0)
    assert any(r.reason == "not_nearest" for r in near_0.rejected)


@pytest.mark.parametrize(
    "target, reason",
    [
        ([1.0, 1.0, 1.0], "out_of_reach"),
        ([0.0, -0.35, 0.1], "waist_range"),  # behind the robot: the waist would need -90 deg
        ([math.nan, 0.3, 0.1], "bad_input"),
        ([math.inf, 0.3, 0.1], "bad_input"),
        (["a", 0.3, 0.1], "bad_input"),
        ([0.3, 0.1], "bad_input"),
    ],
)
def test_unreachable_and_malformed_targets_answer_clearly(arm, target, reason):
    res = solve(arm, target)
    assert res.joints_deg is None and res.reason == reason


def test_snap_option_reproduces_eq6(arm):
    from dataclasses import replace

    snapping = replace(arm, snap_theta1=True)
    p = [0.003, 0.40, 0.10]  # |py/px| = 133 >= t_pi
    assert solve(arm, p).joints_deg[0] == pytest.approx(math.degrees(math.atan2(0.40, 0.003)))
    snapped = [b for b in ik_branches(snapping, p) if b.joints_deg is not None]
    assert snapped[0].joints_deg[0] == pytest.approx(90.0)
    # the snap misses the target by r * sin(0.43 deg) = 3 mm, so step 2 (FK check) rejects it
    assert np.linalg.norm(fk(arm, snapped[0].joints_deg) - p) == pytest.approx(0.003, abs=1e-4)
    assert solve(snapping, p).reason == "fk_mismatch"


def test_batch_kernel_agrees_with_the_detailed_path(arm):
    targets = np.concatenate(
        [working_region_targets(400, 1), np.random.default_rng(2).uniform(-0.6, 0.6, (400, 3))]
    )
    joints, codes = solve_batch(arm, targets)
    for p, q, code in zip(targets, joints, codes, strict=True):
        res = solve(arm, p)
        assert REASONS[code] == res.reason
        if res.joints_deg is None:
            assert np.all(np.isnan(q))
        else:
            assert np.allclose(q, res.joints_deg, atol=1e-9)
        fast_q, fast_reason = solve_fast(arm, p)
        assert fast_reason == res.reason


def test_batch_kernel_uses_the_previous_state(arm):
    p = np.array([[-0.05, 0.0, 0.30]] * 2)
    prev = np.array([[10, 160, -70, -90], [170, 150, -90, -60]], dtype=float)
    joints, codes = solve_batch(arm, p, prev)
    assert codes.tolist() == [0, 0]
    assert abs(joints[0, 0]) < 1e-6 and joints[1, 0] == pytest.approx(180.0)


def _compare_fast_with_detailed(arm, p, prev):
    """solve_fast and solve() on one target: the same reason, and the same joints joint by joint."""
    res = solve(arm, p, prev)
    q, reason = solve_fast(arm, p, prev)
    assert reason == res.reason, (arm.a2, p, reason, res.reason)
    if res.joints_deg is None:
        assert q is None
    else:
        assert np.allclose(q, res.joints_deg, atol=1e-9), (arm.a2, p, q, res.joints_deg)
    return res.joints_deg


def test_fast_path_never_answers_for_another_arm(tmp_path):
    # Two configs that differ only in a2 (the elbow-wrist link), loaded alternately in one process, each
    # dropped after use: a new arm may then sit at a freed arm's address, and a cache keyed by id(arm)
    # would hand it the old link lengths (and its FK check would pass on the same stale numbers).
    from importlib import resources

    from palmpick.config import load_config

    text = resources.files("palmpick.configs").joinpath("paper.toml").read_text()
    assert "a = 0.179" in text
    paths = []
    for a2 in ("0.179", "0.150"):
        path = tmp_path / f"a2_{a2}.toml"
        path.write_text(text.replace("a = 0.179", f"a = {a2}"))
        paths.append(path)
    targets = working_region_targets(150, 7)
    compared = 0
    differ = 0
    for i, p in enumerate(targets):
        answers = []
        for path in paths[i % 2 :] + paths[: i % 2]:
            arm = load_config(path).arm
            answers.append(_compare_fast_with_detailed(arm, p, None))
            compared += 1
            del arm
        if all(a is not None for a in answers) and not np.allclose(answers[0], answers[1], atol=1e-6):
            differ += 1
    # the two arms must really answer differently, or the test would not tell them apart
    assert differ > len(targets) // 2, differ
    print(f"{compared} solve_fast answers compared with solve(); {differ} targets where the arms differ")


# -- the compiled kernel (arm/_ik_c) against the detailed path ---------------------------------------------


def _assert_same_as_detailed(arm, targets, prev, pitch, joints, codes, singles):
    """Every batch row and every single answer equal solve()'s: the reason, and the joints joint by joint.
    Returns how many of the targets had more than one survivor (the smoothness step chose)."""
    chose = 0
    for i, p in enumerate(targets):
        pv = None if prev is None else prev[i]
        res = solve(arm, p, pv, pitch)
        chose += any(r.reason == "not_nearest" for r in res.rejected)
        q1, why = singles[i]
        if REASONS[codes[i]] != res.reason or why != res.reason:
            # only on a range's edge, where the two closed forms' rounding (amplified by eq. 13 at the
            # stretched arm) puts the deciding joint on either side of it: both are right to that rounding
            _assert_on_the_edge(arm, p, res, joints[i], REASONS[codes[i]], why)
            continue
        if res.joints_deg is None:
            assert np.all(np.isnan(joints[i])) and q1 is None
        else:
            tol = _joint_tolerance_deg(res.joints_deg[2])
            assert np.all(np.abs(joints[i] - res.joints_deg) <= tol), (p, joints[i], res.joints_deg, tol)
            assert np.all(np.abs(np.array(q1) - res.joints_deg) <= tol), (p, q1, res.joints_deg, tol)
            assert np.linalg.norm(fk(arm, joints[i]) - p) < 1e-12  # 1e-9 mm
    return chose


_EDGES = {  # the rule of _check (arm/selection.py) each reason applies: (joint index, bounds)
    "theta2_range": (1, lambda arm: (max(0.0, arm.limits_deg[1][0]), min(180.0, arm.limits_deg[1][1]))),
    "theta3_range": (
        2,
        lambda arm: (max(-arm.theta3_max_deg, arm.limits_deg[2][0]), min(0.0, arm.limits_deg[2][1])),
    ),
    "waist_range": (
        0,
        lambda arm: (
            max(arm.waist_range_deg[0], arm.limits_deg[0][0]),
            min(arm.waist_range_deg[1], arm.limits_deg[0][1]),
        ),
    ),
}


def _assert_on_the_edge(arm, p, res, kernel_q, kernel_why, single_why):
    """The kernel and solve() disagree on whether a target is solved: allowed only when the solved answer
    reaches the target and its deciding joint lies on the refused range's edge within the conditioning
    tolerance of _joint_tolerance_deg."""
    from palmpick.arm.selection import ANGLE_EPS_DEG

    whys = {kernel_why, single_why, res.reason}
    assert len(whys - {None}) == 1 and None in whys, (p, kernel_why, single_why, res.reason)
    refused = (whys - {None}).pop()
    assert refused in _EDGES, (p, refused, "disagreement outside a range rule")
    q = np.asarray(res.joints_deg if res.joints_deg is not None else kernel_q, dtype=float)
    assert np.all(np.isfinite(q)) and np.linalg.norm(fk(arm, q) - p) < 1e-12, (p, q)
    j, bounds = _EDGES[refused]
    lo, hi = bounds(arm)
    tol = _joint_tolerance_deg(q[2])[j]
    edge = min(abs(q[j] - (lo - ANGLE_EPS_DEG)), abs(q[j] - (hi + ANGLE_EPS_DEG)))
    assert edge <= tol, (p, refused, q, edge, tol)


def _joint_tolerance_deg(theta3_deg: float) -> np.ndarray:
    """How far two correct closed forms may differ joint by joint: 1e-9 deg, except where eq. (13) is
    ill-conditioned. theta3 = acos(c3) turns an error e in c3 (a few ulp, from the order of the sums) into
    e / |sin theta3|, and sqrt(2 e) at the stretched or folded arm; theta2 and theta4 shift with it. Both
    answers then still land on the target (asserted by FK beside this)."""
    e = 1e-14
    s3 = abs(math.sin(math.radians(theta3_deg)))
    d = math.degrees(min(math.sqrt(2 * e), e / s3 if s3 > 0 else math.inf))
    return np.array([1e-9, 1e-9 + 2 * d, 1e-9 + d, 1e-9 + 2 * d])


posture = st.tuples(angles, angles, angles, angles)
point = st.tuples(*(st.floats(-0.7, 0.7, allow_nan=False) for _ in range(3)))


def test_compiled_kernel_equals_the_detailed_path_over_the_workspace(arm, record_property):
    # targets of the whole workspace: FK of any posture with the requested pitch (reachable or not by the
    # four steps' rules), points of the box around the arm (most out of reach), and the z0 axis (the free
    # waist); any previous state or none; the paper's waist snap on or off
    from dataclasses import replace

    tally = {"targets": 0, "solved": 0}

    @settings(max_examples=150, deadline=None)
    @given(
        postures=st.lists(posture, min_size=1, max_size=24),
        points=st.lists(point, max_size=8),
        prevs=st.one_of(st.none(), st.lists(posture, min_size=34, max_size=34)),
        pitch=st.sampled_from([0.0, 0.0, 20.0, -35.0]),
        snap=st.booleans(),
    )
    def check(postures, points, prevs, pitch, snap):
        a = replace(arm, snap_theta1=True) if snap else arm
        q = np.array(postures, dtype=float)
        q[:, 3] = pitch - q[:, 1] - q[:, 2]
        targets = np.concatenate([fk(a, q), np.array(points).reshape(-1, 3), [[0.0, 0.0, 0.35]]])
        prev = None if prevs is None else np.array(prevs, dtype=float)[: len(targets)]
        joints, codes = solve_batch(a, targets, prev, pitch)
        singles = [
            solve_point(a, *map(float, p), None if prev is None else tuple(prev[i]), pitch)
            for i, p in enumerate(targets)
        ]
        tally["chose"] = tally.get("chose", 0) + _assert_same_as_detailed(
            a, targets, prev, pitch, joints, codes, singles
        )
        tally["targets"] += len(targets)
        tally["solved"] += int(np.sum(codes == 0))
        for c in codes:
            tally[REASONS[c]] = tally.get(REASONS[c], 0) + 1

    check()
    record_property("kernel_vs_detailed", tally)
    print("compiled kernel vs solve():", tally)
    # the draws reached solved targets and refusals alike, or the comparison proved little
    assert (
        tally["solved"] > 0.2 * tally["targets"]
        and tally["targets"] - tally["solved"] > 0.1 * tally["targets"]
    )


def test_compiled_kernel_exercises_every_reason(arm):
    # the property test above draws at random: here the kernel is shown to reach each reason and to
    # choose between survivors (not_nearest) on a grid of the box, all compared with solve()
    from dataclasses import replace

    g = np.linspace(-0.62, 0.62, 21)
    targets = np.stack(np.meshgrid(g, g, np.linspace(-0.3, 0.65, 11)), -1).reshape(-1, 3)
    # beside the y0 axis, where the paper's snap (eq. 6, |py/px| >= t_pi) misses by millimetres
    near_axis = np.stack(np.broadcast_arrays(0.002, np.linspace(0.25, 0.45, 9)[:, None], [0.0, 0.1]), -1)
    targets = np.concatenate([targets, near_axis.reshape(-1, 3), [[-0.05, 0.0, 0.30]]])
    seen = {}
    chose = 0
    for a in (arm, replace(arm, snap_theta1=True)):
        joints, codes = solve_batch(a, targets)
        singles = [solve_point(a, *map(float, p)) for p in targets]
        chose += _assert_same_as_detailed(a, targets, None, 0.0, joints, codes, singles)
        for c in codes:
            seen[REASONS[c]] = seen.get(REASONS[c], 0) + 1
    print("reasons over the grid:", seen, "targets with a choice between survivors:", chose)
    assert chose > 0
    assert set(seen) >= {None, "out_of_reach", "interference", "fk_mismatch", "theta2_range", "waist_range"}


def test_compiled_kernel_on_every_core_equals_one_at_a_time(arm):
    # 40,000 targets run on every core (batch splits above 8,192 a thread); each row equals the single
    # path's answer, and a sample of them the detailed path's
    from palmpick.arm import _ik

    rng = np.random.default_rng(11)
    targets = np.concatenate([working_region_targets(30_000, 5), rng.uniform(-0.6, 0.6, (10_000, 3))])
    prev = rng.uniform(-90, 90, (len(targets), 4))
    joints, codes = solve_batch(arm, targets, prev)
    threads = _ik.Solver(kernel_params(arm)).batch(targets, prev, np.empty((len(targets), 4)), codes.copy())
    print(f"batch on {threads} threads, {_ik.simd()}")
    for i in range(len(targets)):
        q, why = solve_point(arm, *targets[i], tuple(prev[i]))
        assert REASONS[codes[i]] == why
        if q is not None:
            assert np.array_equal(joints[i], q) or np.allclose(joints[i], q, rtol=0, atol=1e-9)
    sample = slice(None, None, 200)
    singles = [solve_point(arm, *p, tuple(v)) for p, v in zip(targets[sample], prev[sample], strict=True)]
    _assert_same_as_detailed(arm, targets[sample], prev[sample], 0.0, joints[sample], codes[sample], singles)


@pytest.mark.parametrize("point", sorted(TABLE2))
def test_table2_points_through_the_compiled_kernel(arm, point):
    ref = TABLE2[point]
    res = solve(arm, ref["p"])
    q, why = solve_point(arm, *ref["p"])
    joints, codes = solve_batch(arm, [ref["p"]] * 5)  # the vector pass with four lanes and a spare
    assert why is None and codes.tolist() == [0] * 5
    assert np.allclose(q, res.joints_deg, rtol=0, atol=1e-9)
    assert np.allclose(joints, res.joints_deg, rtol=0, atol=1e-9)
    # the paper's optimised row (A's theta4 with the printed sign slip corrected, as above)
    printed = np.array(ref["optimised"])
    if point == "A":
        printed[3] = +37.9
    assert np.allclose(q, printed, atol=0.1)


def test_compiled_kernel_refuses_bad_input_like_solve(arm):
    for target, prev in [
        ((math.nan, 0.3, 0.1), None),
        ((math.inf, 0.3, 0.1), None),
        ((0.0, 0.3, 0.1), (0.0, math.nan, 0.0, 0.0)),
    ]:
        assert solve(arm, target, prev).reason == "bad_input"
        assert solve_point(arm, *target, prev) == (None, "bad_input")
        joints, codes = solve_batch(arm, [target], None if prev is None else [prev])
        assert REASONS[codes[0]] == "bad_input" and np.all(np.isnan(joints))
    with pytest.raises(ValueError):
        solve_batch(arm, np.zeros((3, 2)))


def test_kernel_trig_matches_libm():
    from palmpick.arm import _ik

    rng = np.random.default_rng(0)
    ys, xs = rng.normal(size=(2, 20_000)) * rng.choice([1e-9, 1e-3, 1.0, 1e3], size=(2, 20_000))
    worst = max(abs(_ik.atan2(y, x) - math.atan2(y, x)) for y, x in zip(ys, xs, strict=True))
    assert worst < 1e-15
    for y, x in [
        (0.0, 0.0),
        (-0.0, 0.0),
        (0.0, -0.0),
        (-0.0, -1.0),
        (1.0, 0.0),
        (0.0, -1.0),
        (-1.0, -1e-300),
    ]:
        assert _ik.atan2(y, x) == pytest.approx(math.atan2(y, x), abs=5e-16)  # 1 ulp of pi
        assert math.copysign(1.0, _ik.atan2(y, x)) == math.copysign(1.0, math.atan2(y, x))


def test_the_plain_x86_64_build_answers_as_the_avx2_one(arm, tmp_path):
    # a CPU without AVX2+FMA runs the same kernel compiled for plain x86-64: the same answers
    import subprocess
    import sys

    from palmpick.arm import _ik

    rng = np.random.default_rng(4)
    targets = np.concatenate([working_region_targets(3000, 9), rng.uniform(-0.6, 0.6, (1000, 3))])
    np.save(tmp_path / "t.npy", targets)
    code = (
        "import sys, numpy as np; from palmpick.config import load_config; from palmpick.arm import _ik;"
        "from palmpick.arm.selection import solve_batch;"
        f"t = np.load({str(tmp_path / 't.npy')!r}); j, c = solve_batch(load_config().arm, t);"
        f"np.save({str(tmp_path / 'j.npy')!r}, j); np.save({str(tmp_path / 'c.npy')!r}, c); print(_ik.simd())"
    )
    env = {**__import__("os").environ, "PALMPICK_IK_NO_AVX2": "1"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "x86-64"
    joints, codes = solve_batch(arm, targets)
    print("in-process build:", _ik.simd())
    assert np.array_equal(np.load(tmp_path / "c.npy"), codes)
    other = np.load(tmp_path / "j.npy")
    assert np.array_equal(np.isnan(other), np.isnan(joints))
    assert np.nanmax(np.abs(other - joints)) < 1e-9
