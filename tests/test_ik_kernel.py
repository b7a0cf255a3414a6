"""The compiled IK kernel's own parts (arm/_ik_c): its atan2 against libm, its four-lane form against its
one-target form, the lanes the four-lane pass hands to the one-target pass (arms whose waist range is
wider than half a turn, or whose elbow's range lies on the other side of theta3 = 0, so that a lane has two
waist angles or two elbows to try), ties, step 2 inside the fast pass, and bad input among good targets.

The comparisons with the detailed path (selection.solve) reuse tests/test_arm_kinematics.py's rule: the
same reason and the same joints to 1e-9 deg, except on a range's edge where two correct closed forms may
round to either side."""

import math
import os
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from palmpick.arm import _ik
from palmpick.arm.kinematics import BRANCHES, fk, wrap_deg
from palmpick.arm.selection import (
    FK_TOLERANCE_M,
    REASONS,
    kernel_params,
    solve,
    solve_batch,
    solve_point,
)
from tests.test_arm_kinematics import _assert_same_as_detailed, _joint_tolerance_deg, working_region_targets

FKTOL = 17  # kernel_params' index of the FK tolerance (arm/_kernel.py's layout)


def _ulps(a: float, b: float) -> float:
    return 0.0 if a == b else abs(a - b) / math.ulp(abs(b)) if b != 0.0 else math.inf


def test_atan2_is_libm_to_2_ulp_in_every_octant():
    rng = np.random.default_rng(5)
    n = 60_000
    scale = rng.choice([1e-300, 1e-9, 1e-3, 1.0, 1e3, 1e300], size=(2, n))
    ys, xs = rng.normal(size=(2, n)) * scale
    # each octant's edges too: |y| = |x|, |y| = tan(pi/8) |x| (where t switches form), the axes
    t8 = math.tan(math.pi / 8)
    edges = [(m * v, v) for v in (1e-3, 1.0, 7.0) for m in (1.0, t8, math.nextafter(t8, 1.0), 1 / t8, 0.0)]
    edges += [(1.0, 0.0), (1e-300, 1.0)]
    pairs = list(zip(ys, xs, strict=True))
    pairs += [(sy * y, sx * x) for y, x in edges for sy in (1, -1) for sx in (1, -1)]
    octants = set()
    worst = 0.0
    for y, x in pairs:
        ref = math.atan2(y, x)
        worst = max(worst, _ulps(_ik.atan2(y, x), ref))
        octants.add((y < 0, x < 0, abs(y) > abs(x)))
    print(f"kernel atan2 vs libm: worst {worst} ulp over {len(pairs)} pairs, {len(octants)} octants")
    assert len(octants) == 8 and worst <= 2.0
    # signed zeros and the axes exactly as libm's; NaN in, NaN out
    for y, x in [(0.0, 0.0), (-0.0, 0.0), (0.0, -0.0), (-0.0, -0.0), (-0.0, -1.0), (1.0, 0.0), (-1.0, -0.0)]:
        a, b = _ik.atan2(y, x), math.atan2(y, x)
        assert a == b and math.copysign(1.0, a) == math.copysign(1.0, b), (y, x, a, b)
    assert math.isnan(_ik.atan2(math.nan, 1.0)) and math.isnan(_ik.atan2(0.0, math.nan))


def _wide_waist(arm):
    """The waist's range and limits widened to [-90, 270] deg: both waist angles of eq. (6) pass in most
    lanes, and the four-lane pass takes waist angle 1 wherever py < 0 (the range's middle points along +y)."""
    joints = (replace(arm.joints[0], limits_deg=(-90.0, 270.0)), *arm.joints[1:])
    return replace(arm, waist_range_deg=(-90.0, 270.0), joints=joints)


def _elbow_offset(arm):
    """A theta3 offset of 100 deg: the elbow's D-H range is [-50, 100] deg, on the positive side of 0, so
    the four-lane pass takes +|theta3| and both elbows pass wherever |theta3| < 50 deg."""
    dh = (*arm.dh[:2], replace(arm.dh[2], theta_offset_deg=100.0), arm.dh[3])
    return replace(arm, dh=dh)


def _waist_offset(arm):
    """A waist offset of 40 deg: the range's middle no longer points along an axis."""
    return replace(arm, dh=(replace(arm.dh[0], theta_offset_deg=40.0), *arm.dh[1:]))


ARMS = {
    "paper": lambda a: a,
    "wide waist": _wide_waist,
    "elbow offset": _elbow_offset,
    "waist offset": _waist_offset,
}


def _targets(arm, n, seed):
    """FK of postures in every joint's range (level gripper), the arm stretched (theta3 = 0, where the two
    elbows meet), points of the box around it (most out of reach) and the z0 axis."""
    rng = np.random.default_rng(seed)
    lim = arm.limits_deg
    q = rng.uniform(lim[:, 0], lim[:, 1], (n, 4))
    q[: n // 8, 2] = 0.0
    off = [r.theta_offset_deg for r in arm.dh]
    q[:, 3] = -(q[:, 1] + off[1]) - (q[:, 2] + off[2]) - off[3]  # theta2 + theta3 + theta4 = 0
    return np.concatenate([fk(arm, q), rng.uniform(-0.6, 0.6, (n // 4, 3)), [[0.0, 0.0, 0.3]]])


@pytest.mark.parametrize("name", sorted(ARMS))
def test_each_lane_gets_its_own_candidates(arm, name, record_property):
    # every arm's kernel against the detailed path, with and without previous states; the counts show
    # that the draws made lanes of one vector choose between branches of both waist angles and elbows
    a = ARMS[name](arm)
    targets = _targets(a, 480, 3)
    rng = np.random.default_rng(4)
    tally = {"targets": 0, "solved": 0, "chose": 0, "two waist angles": 0, "two elbows": 0}
    for prev in (None, rng.uniform(-180, 180, (len(targets), 4))):
        joints, codes = solve_batch(a, targets, prev)
        singles = [
            solve_point(a, *map(float, p), None if prev is None else tuple(prev[i]))
            for i, p in enumerate(targets)
        ]
        tally["chose"] += _assert_same_as_detailed(a, targets, prev, 0.0, joints, codes, singles)
        for i, p in enumerate(targets):
            res = solve(a, p, None if prev is None else prev[i])
            survivors = [r.branch for r in res.rejected if r.reason == "not_nearest"]
            survivors += [res.branch] if res.branch else []
            waists = [b.split("/")[0] for b in survivors]
            tally["two waist angles"] += len(set(waists)) > 1
            tally["two elbows"] += len(set(waists)) < len(waists)
        tally["targets"] += len(targets)
        tally["solved"] += int(np.sum(codes == 0))
    record_property(f"kernel_{name}", tally)
    print(name, tally)
    assert tally["solved"] > 0.3 * tally["targets"] and tally["chose"] > 0
    if name == "wide waist":
        assert tally["two waist angles"] > 0.05 * tally["targets"]
    if name == "elbow offset":
        assert tally["two elbows"] > 0.05 * tally["targets"]


def _plain_build(code: str, tmp_path) -> str:
    env = {**os.environ, "PALMPICK_IK_NO_AVX2": "1"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_four_lanes_equal_one_target_bit_for_bit_in_the_plain_build(tmp_path):
    # the plain x86-64 build has no FMA, so its four-lane pass (ik_lane4) and its one-target pass (ik_lane,
    # solve_point) round alike: the same joints to the bit, signed zeros included, for every arm above
    code = """
import numpy as np
from palmpick.config import load_config
from palmpick.arm import _ik
from palmpick.arm.selection import solve_batch, solve_point
from tests.test_ik_kernel import ARMS, _targets
assert _ik.simd() == "x86-64"
base = load_config().arm
rng = np.random.default_rng(8)
n = 0
for name, make in sorted(ARMS.items()):
    arm = make(base)
    t = _targets(arm, 600, 9)
    for prev in (None, rng.uniform(-180, 180, (len(t), 4))):
        j, c = solve_batch(arm, t, prev)
        for i, p in enumerate(t):
            q, why = solve_point(arm, *map(float, p), None if prev is None else tuple(prev[i]))
            if q is None:
                assert why is not None and np.all(np.isnan(j[i])), (name, i)
                continue
            assert c[i] == 0 and j[i].tobytes() == np.array(q).tobytes(), (name, p, j[i], q)
            n += 1
print(n)
"""
    n = int(_plain_build(code, tmp_path))
    print(f"{n} solved targets equal to the bit")
    assert n > 2000


def _tied_reference(a, b):
    """A previous state exactly as far from joints a as from b (every joint's difference the same size,
    the waist's taken the short way round as the kernel does), or None where rounding forbids one."""
    m = (a + b) / 2.0
    da, db = a - m, b - m
    if not np.all(da == -db) or np.any(np.abs(da[0]) >= 180.0):
        return None
    return m


def _batch_of_four(a, p, ref):
    joints, codes = solve_batch(a, [p] * 4, ref)  # four lanes of one vector
    assert codes.tolist() == [0] * 4 and all(j.tobytes() == joints[0].tobytes() for j in joints)
    return joints[0]


def _single(a, p, ref):
    q, why = solve_point(a, *map(float, p), tuple(map(float, ref)))
    assert why is None
    return np.array(q)


@pytest.mark.parametrize("name", ["wide waist", "elbow offset"])
def test_a_tie_goes_to_the_first_branch_in_the_papers_order(arm, name):
    # two survivors at exactly the same distance from the previous state: whichever candidate the
    # four-lane pass computes, the answer is the first in the branch order (waist 0 before 1, elbow
    # -|theta3| before +|theta3|), as the one-target pass and the detailed path's stable sort give it. Each path's tie is
    # made from its own joints (each candidate chosen by a reference at itself): the AVX2 build's FMA and
    # the one-target pass round the last bit differently.
    a = ARMS[name](arm)
    ties = {"batch": 0, "single": 0}
    for p in _targets(a, 800, 12)[:800]:
        res = solve(a, p)
        others = [r for r in res.rejected if r.reason == "not_nearest"]
        if res.joints_deg is None or not others:
            continue
        pair = {res.branch: res.joints_deg, others[0].branch: np.array(others[0].joints_deg)}
        first, second = sorted(pair, key=BRANCHES.index)
        for path, run in [("batch", _batch_of_four), ("single", _single)]:
            cand = {br: run(a, p, q) for br, q in pair.items()}
            assert np.all(np.abs(cand[first] - pair[first]) <= _joint_tolerance_deg(pair[first][2]))
            ref = _tied_reference(cand[first], cand[second])
            if ref is None:
                continue
            assert run(a, p, ref).tobytes() == cand[first].tobytes(), (path, p, ref, cand)
            ties[path] += 1
    print(f"{name}: exact ties, each answered by the first branch: {ties}")
    assert min(ties.values()) >= 10


def test_step_2_is_checked_inside_the_fast_pass(arm):
    # FK of eq. (1) is evaluated in the fast pass itself, in batch and one target at a time: with a
    # tolerance of 1e-30 m only the candidates whose FK lands to the last bit pass (the rest are left to the
    # exact pass, which names the reason: fk_mismatch); with 1 nm every target of the working region is
    # solved, as with the default 1 um
    targets = working_region_targets(2000, 7)
    p = kernel_params(arm)
    assert p[FKTOL] == FK_TOLERANCE_M
    for tol in (1e-30, 1e-9):
        p[FKTOL] = tol
        s = _ik.Solver(p)
        out, codes = np.empty((len(targets), 4)), np.empty(len(targets), dtype=np.int8)
        s.batch(targets, None, out, codes)
        singles = [s.solve(*map(float, t)) for t in targets]
        for path, got in [
            ("batch", codes.tolist()),
            ("single", [0 if isinstance(r, tuple) else r for r in singles]),
        ]:
            reasons = {REASONS[c]: got.count(c) for c in set(got)}
            print(f"FK tolerance {tol:g} m, {path}: {reasons}")
            if tol < 1e-20:
                assert reasons["fk_mismatch"] > 0.6 * len(targets)
            else:
                assert reasons == {None: len(targets)}


def test_bad_input_among_good_targets_changes_no_neighbour(arm):
    # NaN and inf rows (targets or previous states) inside vectors of good ones: those rows are bad_input
    # with NaN joints, every other row is what it is alone, unreachable rows keep their reasons
    rng = np.random.default_rng(13)
    targets = np.concatenate([working_region_targets(61, 2), rng.uniform(-0.6, 0.6, (30, 3))])
    prev = rng.uniform(-90, 90, (len(targets), 4))
    bad_t, bad_p = np.arange(0, len(targets), 7), np.arange(3, len(targets), 11)
    targets[bad_t, rng.integers(0, 3, len(bad_t))] = rng.choice([math.nan, math.inf, -math.inf], len(bad_t))
    prev[bad_p, rng.integers(0, 4, len(bad_p))] = math.nan
    joints, codes = solve_batch(arm, targets, prev)
    bad = set(bad_t) | set(bad_p)
    reasons = {}
    for i, (t, v) in enumerate(zip(targets, prev, strict=True)):
        alone_q, alone_c = solve_batch(arm, [t], [v])
        assert codes[i] == alone_c[0] and np.array_equal(joints[i], alone_q[0], equal_nan=True), i
        assert REASONS[codes[i]] == solve(arm, t, v).reason
        if i in bad:
            assert REASONS[codes[i]] == "bad_input" and np.all(np.isnan(joints[i]))
        reasons[REASONS[codes[i]]] = reasons.get(REASONS[codes[i]], 0) + 1
    print(reasons)
    assert reasons["bad_input"] == len(bad) and reasons[None] > 30 and reasons.get("out_of_reach", 0) > 3


@pytest.mark.parametrize("pitch", [200.0, -190.0, 540.0])
def test_a_pitch_beyond_half_a_turn_is_the_same_pitch(arm, pitch):
    # the kernel takes the pitch modulo a turn (theta4's wrap assumes |phi| <= pi): the same answers as
    # the detailed path with the pitch as given. The wrist's limits are opened to +-400 deg so that a
    # theta4 wrapped a turn too far would pass its limit check and show, not go to the exact pass.
    arm = replace(arm, joints=(*arm.joints[:3], replace(arm.joints[3], limits_deg=(-400.0, 400.0))))
    rng = np.random.default_rng(21)
    q = rng.uniform(arm.limits_deg[:, 0], arm.limits_deg[:, 1], (300, 4))
    q[:, 3] = wrap_deg(pitch - q[:, 1] - q[:, 2])
    targets = np.concatenate([fk(arm, q), rng.uniform(-0.6, 0.6, (60, 3))])
    joints, codes = solve_batch(arm, targets, None, pitch)
    singles = [solve_point(arm, *map(float, p), None, pitch) for p in targets]
    _assert_same_as_detailed(arm, targets, None, pitch, joints, codes, singles)
    solved = int(np.sum(codes == 0))
    print(f"pitch {pitch}: {solved} of {len(targets)} solved")
    assert solved > 50
