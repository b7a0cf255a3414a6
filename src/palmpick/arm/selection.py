"""The paper's four-step choice among the IK branches (2.5), with a reason for every rejected candidate.

1. Mechanical interference: the elbow may not fold past theta3max (eq. 21's bound, |theta3| <= theta3max)
   and the wrist must stay inside its servo's limits.
2. Correctness: each candidate is put through FK (eq. 1) and must land on the target.
3. Rationality: theta2 in [0, pi] (eq. 20, the main arm stays above the base), theta3 in [-theta3max, 0]
   (eq. 21), the waist in its working range (2.8.2), each also inside the joint's configured limits.
4. Smoothness: the survivor nearest to the previous joint state (or, with none, to the zero pose).

An unreachable target gives joints_deg None and the reason, never an exception.

solve() is the detailed path (every candidate and every reason). solve_batch, solve_point and solve_fast
give the same answer and reason through the compiled kernel (arm/_ik_c/ik.c, built at install), which
applies steps 1, 2 and 3 to every branch that passes the waist and elbow checks and takes the nearest
survivor (step 4): a survivor passes all three steps whatever their order. Any target where nothing
survives (whose reason must be told in the paper's order) is solved again with the steps in that order.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

from palmpick.arm.kinematics import fk_point, ik_branches, wrap_deg
from palmpick.arm.model import ArmModel

if TYPE_CHECKING:
    from palmpick.arm._ik import Solver

REASONS = (
    None,
    "out_of_reach",
    "interference",
    "fk_mismatch",
    "theta2_range",
    "theta3_range",
    "waist_range",
    "not_nearest",
    "bad_input",
)
FK_TOLERANCE_M = 1e-6  # the closed form is exact to ~1e-15 m; the snap of eq. (6) costs up to 4.4 mm
ANGLE_EPS_DEG = 1e-9

Joints = tuple[float, float, float, float]


class Candidate(NamedTuple):
    joints_deg: Joints
    branch: str


class Rejected(NamedTuple):
    joints_deg: Joints | None
    branch: str
    reason: str


class IKResult(NamedTuple):
    """solve()'s answer: joints_deg is four plain floats (one target is solved without numpy), or None and
    the reason. Candidate, Rejected and IKResult are NamedTuples, immutable records that cost start-up
    nothing to define (a frozen dataclass generates and compiles six methods at import)."""

    target_m: tuple[float, float, float]
    joints_deg: Joints | None
    reason: str | None
    branch: str | None = None
    candidates: tuple[Candidate, ...] = ()
    rejected: tuple[Rejected, ...] = ()

    def to_json(self) -> dict:
        return {
            "target_m": list(self.target_m),
            "joints_deg": None if self.joints_deg is None else list(self.joints_deg),
            "reason": self.reason,
            "branch": self.branch,
            "candidates": [{"joints_deg": list(c.joints_deg), "branch": c.branch} for c in self.candidates],
            "rejected": [
                {
                    "joints_deg": None if r.joints_deg is None else list(r.joints_deg),
                    "branch": r.branch,
                    "reason": r.reason,
                }
                for r in self.rejected
            ],
        }


def _in(value: float, lo: float, hi: float) -> bool:
    return lo - ANGLE_EPS_DEG <= value <= hi + ANGLE_EPS_DEG


def _check(arm: ArmModel, q: Joints, target: tuple[float, float, float]) -> str | None:
    """Steps 1-3 for one candidate: the first reason it fails, or None."""
    lim = [j.limits_deg for j in arm.joints]
    # (1) mechanical interference
    if abs(q[2]) > arm.theta3_max_deg + ANGLE_EPS_DEG or not _in(q[3], *lim[3]):
        return "interference"
    # (2) correctness by FK
    if math.dist(fk_point(arm, q), target) > FK_TOLERANCE_M:
        return "fk_mismatch"
    # (3) rationality
    if not (_in(q[1], 0.0, 180.0) and _in(q[1], *lim[1])):
        return "theta2_range"
    if not (_in(q[2], -arm.theta3_max_deg, 0.0) and _in(q[2], *lim[2])):
        return "theta3_range"
    if not (_in(q[0], *arm.waist_range_deg) and _in(q[0], *lim[0])):
        return "waist_range"
    return None


def joint_distance(a, b) -> float:
    """Joint-space distance in degrees between two postures, the waist difference taken the short way round."""
    d = [float(x) - float(y) for x, y in zip(a, b, strict=True)]
    d[0] = wrap_deg(d[0])
    return math.sqrt(sum(v * v for v in d))


def _numbers(values, n: int) -> tuple[float, ...]:
    """n floats from any sequence of n numbers (a list, a tuple, a numpy row); else ValueError."""
    v = tuple(float(x) for x in values)
    if len(v) != n:
        raise ValueError(f"expected {n} numbers, got {len(v)}")
    return v


def _waist_centre(arm: ArmModel) -> float:
    lo, hi = arm.waist_range_deg
    return (lo + hi) / 2.0


def solve(arm: ArmModel, target_m, prev_deg=None, pitch_deg: float = 0.0) -> IKResult:
    """Detailed path: every branch, every rejection with its reason, then the choice (CLI, Table 2, tests)."""
    try:
        tgt = _numbers(target_m, 3)
        prev = None if prev_deg is None else _numbers(prev_deg, 4)
    except (TypeError, ValueError):
        return IKResult((math.nan, math.nan, math.nan), None, "bad_input")
    target = (tgt[0], tgt[1], tgt[2])
    if not all(map(math.isfinite, target)) or (prev is not None and not all(map(math.isfinite, prev))):
        return IKResult(target, None, "bad_input")
    fallback = prev[0] if prev is not None else _waist_centre(arm)
    survivors: list[tuple[Joints, str]] = []
    rejected: list[Rejected] = []
    candidates: list[Candidate] = []
    for br in ik_branches(arm, target, pitch_deg, fallback):
        if br.joints_deg is None:
            rejected.append(Rejected(None, br.name, "out_of_reach"))
            continue
        q = br.joints_deg
        candidates.append(Candidate(q, br.name))
        why = _check(arm, q, target)
        if why is None:
            survivors.append((q, br.name))
        else:
            rejected.append(Rejected(q, br.name, why))
    if not survivors:
        # the reason of the candidate that got furthest through the four steps
        order = {r: i for i, r in enumerate(REASONS[1:7])}
        reason = max((r.reason for r in rejected), key=lambda r: order[r]) if rejected else "out_of_reach"
        return IKResult(target, None, reason, None, tuple(candidates), tuple(rejected))
    # (4) smoothness
    ref = prev if prev is not None else arm.zero_pose
    survivors.sort(key=lambda s: joint_distance(s[0], ref))
    best, name = survivors[0]
    for q, n in survivors[1:]:
        rejected.append(Rejected(q, n, "not_nearest"))
    return IKResult(target, best, None, name, tuple(candidates), tuple(rejected))


def kernel_params(arm: ArmModel, pitch_deg: float = 0.0) -> list[float]:
    """The compiled kernel's 28 parameters (arm/_ik_c/ik.c's Solver, arm/_kernel.py's layout)."""
    p = [
        arm.d1,
        arm.a1,
        arm.a2,
        arm.a3,
        arm.theta3_max_deg,
        arm.t_pi,
        1.0 if arm.snap_theta1 else 0.0,
        *arm.waist_range_deg,
        *(v for j in arm.joints for v in j.limits_deg),
        FK_TOLERANCE_M,
        math.radians(pitch_deg),
        _waist_centre(arm),
        *(r.theta_offset_deg for r in arm.dh),
        *arm.zero_pose,
    ]
    return [float(v) for v in p]


def solver(arm: ArmModel, pitch_deg: float = 0.0) -> Solver:
    """The compiled kernel for this arm and pitch (arm/_ik_c), kept on the arm itself.

    ArmModel is frozen, so a kernel made from its own link lengths and limits stays right for as long as
    the instance lives and dies with it (a cache keyed by id(arm) handed a new arm at a freed arm's address
    the old link lengths). dataclasses.replace() makes a new instance with an empty cache.
    """
    try:
        return arm.__dict__["_ik_solvers"][pitch_deg]
    except KeyError:
        try:
            from palmpick.arm._ik import Solver
        except ImportError as exc:  # an install from before the kernel was compiled, or a failed build
            raise ImportError(f"palmpick's compiled IK kernel is missing ({exc}): run `make setup`") from exc

        cache = arm.__dict__.get("_ik_solvers")
        if cache is None:
            cache = {}
            object.__setattr__(arm, "_ik_solvers", cache)  # frozen: the cache is not a field
        s = cache[pitch_deg] = Solver(kernel_params(arm, pitch_deg))
        return s


def warm(arm: ArmModel) -> None:
    """Build the arm's kernel now, not at the first frame (it is compiled at install: this is cheap)."""
    solver(arm)


def solve_batch(arm: ArmModel, targets_m, prev_deg=None, pitch_deg: float = 0.0):
    """N targets on every core: (joints (N, 4) with NaN rows where none, reason codes (N,) int8).

    Same branches, checks and choice as solve(); reason code i means REASONS[i] (0: solved). prev_deg is
    one state for every target ((4,)) or one per target ((N, 4)); it must be finite (ValueError).
    """
    import numpy as np

    t = np.ascontiguousarray(np.atleast_2d(np.asarray(targets_m, dtype=np.float64)))
    if t.ndim != 2 or t.shape[1] != 3:
        raise ValueError(f"targets must be (N, 3), got {t.shape}")
    n = t.shape[0]
    prev = None
    if prev_deg is not None:
        prev = np.ascontiguousarray(np.asarray(prev_deg, dtype=np.float64))
        if prev.shape not in ((4,), (n, 4)):
            prev = np.ascontiguousarray(np.broadcast_to(prev, (n, 4)))
    out = np.empty((n, 4))
    codes = np.empty(n, dtype=np.int8)
    solver(arm, pitch_deg).batch(t, prev, out, codes)
    return out, codes


def solve_point(arm: ArmModel, x: float, y: float, z: float, prev=None, pitch_deg: float = 0.0):
    """One target from plain floats, no numpy on the way: (joints_deg 4-tuple or None, reason or None).

    prev: the previous joints (a 4-tuple is the fast form; any 4 numbers will do) or None.
    """
    r = solver(arm, pitch_deg).solve(x, y, z, prev)
    if r.__class__ is tuple:
        return r, None
    assert isinstance(r, int)  # the kernel's reason code (only on the way out of a miss)
    return None, REASONS[r]


def solve_fast(arm: ArmModel, target_m, prev_deg=None, pitch_deg: float = 0.0):
    """One target per frame through the compiled kernel: (joints_deg (4,) or None, reason or None)."""
    import numpy as np  # the frame path works in arrays: numpy is loaded already (found in sys.modules)

    # tolist(): a numpy row is read element by element far slower than a list of floats
    x, y, z = target_m.tolist() if isinstance(target_m, np.ndarray) else target_m
    if isinstance(prev_deg, np.ndarray):
        prev_deg = prev_deg.tolist()
    r = solver(arm, pitch_deg).solve(x, y, z, prev_deg)
    if r.__class__ is tuple:
        return np.array(r), None
    assert isinstance(r, int)  # the kernel's reason code (only on the way out of a miss)
    return None, REASONS[r]
