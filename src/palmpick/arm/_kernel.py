"""The numba kernel of IK + the four-step choice that palmpick used before its C kernel (arm/_ik_c): kept
as a reference row of `palmpick bench ik` (how far the C kernel moved), not used by the library.

One loop over targets computes the four branches, rejects by interference, FK check and rationality, and
keeps the nearest survivor, with no temporary arrays; prange spreads targets over the cores.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from palmpick.arm.model import ArmModel

# Layout of the parameter vector
D1, A1, A2, A3, T3MAX, TPI, SNAP, WLO, WHI = range(9)
LIM = 9  # 8 values: lo, hi per joint
FKTOL, PITCH, FALLBACK = 17, 18, 19
OFF = 20  # 4 D-H theta offsets (deg)
ZERO = 24  # 4 zero-pose joints (deg): the reference when there is no previous state
N_PARAMS = 28
EPS = 1e-9


def params(arm: ArmModel, pitch_deg: float, fk_tol_m: float) -> np.ndarray:
    p = np.zeros(N_PARAMS)
    p[D1], p[A1], p[A2], p[A3] = arm.d1, arm.a1, arm.a2, arm.a3
    p[T3MAX], p[TPI], p[SNAP] = arm.theta3_max_deg, arm.t_pi, 1.0 if arm.snap_theta1 else 0.0
    p[WLO], p[WHI] = arm.waist_range_deg
    p[LIM : LIM + 8] = arm.limits_deg.reshape(-1)
    p[FKTOL], p[PITCH], p[FALLBACK] = fk_tol_m, math.radians(pitch_deg), float(np.mean(arm.waist_range_deg))
    p[OFF : OFF + 4] = [r.theta_offset_deg for r in arm.dh]
    p[ZERO : ZERO + 4] = arm.zero_pose_deg
    return p


@njit(cache=True, inline="always")
def _wrap(a):
    w = (a + 180.0) % 360.0 - 180.0
    return 180.0 if w == -180.0 else w


@njit(cache=True, inline="always")
def _inside(v, lo, hi):
    return lo - EPS <= v <= hi + EPS


@njit(cache=True, inline="always")
def _fk_error_sq(q0, q1, q2, q3, px, py, pz, p):
    """Squared distance from FK of eq. (1), computed from the candidate's own angles, to the target."""
    r1 = math.radians(q0 + p[OFF])
    r2 = math.radians(q1 + p[OFF + 1])
    r23 = r2 + math.radians(q2 + p[OFF + 2])
    r234 = r23 + math.radians(q3 + p[OFF + 3])
    reach = p[A3] * math.cos(r234) + p[A2] * math.cos(r23) + p[A1] * math.cos(r2)
    ex = math.cos(r1) * reach - px
    ey = math.sin(r1) * reach - py
    ez = p[A3] * math.sin(r234) + p[A2] * math.sin(r23) + p[A1] * math.sin(r2) + p[D1] - pz
    return ex * ex + ey * ey + ez * ez


@njit(cache=True, inline="always")
def _rationality(q0, q1, q2, p):
    """Step 3: 0 if the posture is rational, else the reason code (theta2, theta3, waist)."""
    if not (_inside(q1, 0.0, 180.0) and _inside(q1, p[LIM + 2], p[LIM + 3])):
        return 4
    if not (_inside(q2, -p[T3MAX], 0.0) and _inside(q2, p[LIM + 4], p[LIM + 5])):
        return 5
    if not (_inside(q0, p[WLO], p[WHI]) and _inside(q0, p[LIM], p[LIM + 1])):
        return 6
    return 0


@njit(cache=True)
def _solve(px, py, pz, prev, has_prev, p, out, exact_reason):
    """The four steps for one target.

    Every survivor passes all of steps 1-3 whatever their order, so the fast pass (exact_reason False) runs
    the FK check only on candidates that are also rational. When nothing survives, the paper's order decides
    which reason to report, and the caller reruns with exact_reason True to apply steps 1, 2, 3 in turn.
    """
    d1, a1, a2, a3 = p[D1], p[A1], p[A2], p[A3]
    phi = p[PITCH]
    cphi, sphi = math.cos(phi), math.sin(phi)
    # eq. (6): waist angle of the direct branch
    if abs(px) < 1e-15 and abs(py) < 1e-15:
        base = prev[0] if has_prev else p[FALLBACK]
    elif p[SNAP] > 0.5 and (px == 0.0 or abs(py / px) >= p[TPI]):
        r = py / px if px != 0.0 else py
        base = 90.0 if r >= 0.0 else -90.0
    else:
        base = math.degrees(math.atan2(py, px))
    ref0 = prev[0] if has_prev else p[ZERO]
    ref1 = prev[1] if has_prev else p[ZERO + 1]
    ref2 = prev[2] if has_prev else p[ZERO + 2]
    ref3 = prev[3] if has_prev else p[ZERO + 3]
    tol2 = p[FKTOL] * p[FKTOL]
    best = 1e300
    worst_code = 1
    B = pz - d1 - a3 * sphi
    for k in range(2):
        theta1 = base + 180.0 * k
        t1 = math.radians(theta1)
        A = px * math.cos(t1) + py * math.sin(t1) - a3 * cphi  # eq. (7) minus the a3 term
        c3 = (A * A + B * B - a1 * a1 - a2 * a2) / (2.0 * a1 * a2)  # eq. (11)
        if c3 < -1.0 - 1e-12 or c3 > 1.0 + 1e-12:
            continue  # out_of_reach for both elbows of this waist branch
        c3 = min(1.0, max(-1.0, c3))  # a boundary target lost to rounding (kinematics.C3_ROUNDING)
        s3abs = math.sqrt(max(0.0, 1.0 - c3 * c3))
        for j in range(2):
            s3 = -s3abs if j == 0 else s3abs
            k1 = a2 * c3 + a1
            k2 = a2 * s3
            t2 = math.atan2(k1 * B - k2 * A, k1 * A + k2 * B)  # eqs. (15)-(16), corrected
            t3 = math.atan2(s3, c3)
            q0 = _wrap(theta1) - p[OFF]
            q1 = math.degrees(t2) - p[OFF + 1]
            q2 = math.degrees(t3) - p[OFF + 2]
            q3 = _wrap(math.degrees(phi - t2 - t3)) - p[OFF + 3]
            # (1) interference
            if abs(q2) > p[T3MAX] + EPS or not _inside(q3, p[LIM + 6], p[LIM + 7]):
                worst_code = max(worst_code, 2)
                continue
            if exact_reason:
                # (2) correctness, then (3) rationality, in the paper's order
                if _fk_error_sq(q0, q1, q2, q3, px, py, pz, p) > tol2:
                    worst_code = max(worst_code, 3)
                    continue
                code = _rationality(q0, q1, q2, p)
                if code:
                    worst_code = max(worst_code, code)
                    continue
            else:
                if _rationality(q0, q1, q2, p) or _fk_error_sq(q0, q1, q2, q3, px, py, pz, p) > tol2:
                    continue
            # (4) smoothness
            dw = _wrap(q0 - ref0)
            dist = dw * dw + (q1 - ref1) ** 2 + (q2 - ref2) ** 2 + (q3 - ref3) ** 2
            if dist < best:
                best = dist
                out[0], out[1], out[2], out[3] = q0, q1, q2, q3
    if best < 1e300:
        return 0
    return worst_code


@njit(cache=True)
def solve_one(px, py, pz, prev, has_prev, p, out):
    """Returns 0 with out = joints (deg), or the reason code (selection.REASONS) with out = NaN."""
    for k in range(4):
        out[k] = np.nan
    if not (math.isfinite(px) and math.isfinite(py) and math.isfinite(pz)):
        return 8
    code = _solve(px, py, pz, prev, has_prev, p, out, False)
    if code:
        code = _solve(px, py, pz, prev, has_prev, p, out, True)
    return code


@njit(cache=True, parallel=True)
def solve_many(targets, prev, has_prev, p, out, codes):
    for i in prange(targets.shape[0]):
        codes[i] = solve_one(targets[i, 0], targets[i, 1], targets[i, 2], prev[i], has_prev, p, out[i])
