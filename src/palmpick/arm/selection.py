"""The paper's four-step choice among the IK branches (2.5), with a reason for every rejected candidate.

1. Mechanical interference: the elbow may not fold past theta3max (eq. 21's bound, |theta3| <= theta3max)
   and the wrist must stay inside its servo's limits.
2. Correctness: each candidate is put through FK (eq. 1) and must land on the target.
3. Rationality: theta2 in [0, pi] (eq. 20, the main arm stays above the base), theta3 in [-theta3max, 0]
   (eq. 21), the waist in its working range (2.8.2), each also inside the joint's configured limits.
4. Smoothness: the survivor nearest to the previous joint state (or, with none, to the zero pose).

An unreachable target gives joints_deg None and the reason, never an exception.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from palmpick.arm.kinematics import fk, ik_branches, wrap_deg
from palmpick.arm.model import ArmModel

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


@dataclass(frozen=True)
class Candidate:
    joints_deg: tuple[float, ...]
    branch: str


@dataclass(frozen=True)
class Rejected:
    joints_deg: tuple[float, ...] | None
    branch: str
    reason: str


@dataclass(frozen=True)
class IKResult:
    target_m: tuple[float, float, float]
    joints_deg: np.ndarray | None
    reason: str | None
    branch: str | None = None
    candidates: list[Candidate] = field(default_factory=list)
    rejected: list[Rejected] = field(default_factory=list)

    def to_json(self) -> dict:
        return {
            "target_m": list(self.target_m),
            "joints_deg": None if self.joints_deg is None else [float(v) for v in self.joints_deg],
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


def _check(arm: ArmModel, q: np.ndarray, target: np.ndarray) -> str | None:
    """Steps 1-3 for one candidate: the first reason it fails, or None."""
    lim = arm.limits_deg
    # (1) mechanical interference
    if abs(q[2]) > arm.theta3_max_deg + ANGLE_EPS_DEG or not _in(q[3], *lim[3]):
        return "interference"
    # (2) correctness by FK
    if np.linalg.norm(fk(arm, q) - target) > FK_TOLERANCE_M:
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
    """Joint-space distance in degrees, the waist difference taken the short way round."""
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    d[..., 0] = wrap_deg(d[..., 0])
    return float(np.sqrt(np.sum(d * d)))


def solve(arm: ArmModel, target_m, prev_deg=None, pitch_deg: float = 0.0) -> IKResult:
    """Detailed path: every branch, every rejection with its reason, then the choice (CLI, Table 2, tests)."""
    try:
        target = np.asarray(target_m, dtype=float).reshape(3)
        prev = None if prev_deg is None else np.asarray(prev_deg, dtype=float).reshape(4)
    except (TypeError, ValueError):
        return IKResult((math.nan,) * 3, None, "bad_input")
    tgt = tuple(float(v) for v in target)
    if not np.all(np.isfinite(target)) or (prev is not None and not np.all(np.isfinite(prev))):
        return IKResult(tgt, None, "bad_input")
    fallback = float(prev[0]) if prev is not None else float(np.mean(arm.waist_range_deg))
    survivors: list[tuple[np.ndarray, str]] = []
    rejected: list[Rejected] = []
    candidates: list[Candidate] = []
    for br in ik_branches(arm, target, pitch_deg, fallback):
        if br.joints_deg is None:
            rejected.append(Rejected(None, br.name, "out_of_reach"))
            continue
        q = br.joints_deg
        candidates.append(Candidate(tuple(float(v) for v in q), br.name))
        why = _check(arm, q, target)
        if why is None:
            survivors.append((q, br.name))
        else:
            rejected.append(Rejected(tuple(float(v) for v in q), br.name, why))
    if not survivors:
        # the reason of the candidate that got furthest through the four steps
        order = {r: i for i, r in enumerate(REASONS[1:7])}
        reason = max((r.reason for r in rejected), key=lambda r: order[r]) if rejected else "out_of_reach"
        return IKResult(tgt, None, reason, None, candidates, rejected)
    # (4) smoothness
    ref = prev if prev is not None else arm.zero_pose_deg
    survivors.sort(key=lambda s: joint_distance(s[0], ref))
    best, name = survivors[0]
    for q, n in survivors[1:]:
        rejected.append(Rejected(tuple(float(v) for v in q), n, "not_nearest"))
    return IKResult(tgt, best.copy(), None, name, candidates, rejected)


_kernel: Any = None


def _compiled() -> Any:
    """The numba kernel (arm/_kernel.py), imported at its first use: `palmpick ik`, `map`, `table2` and the
    detailed solve() never pay numba's import (~0.4 s a process). A loop warms it when it is built
    (`warm`), so no frame waits for it."""
    global _kernel
    if _kernel is None:
        from palmpick.arm import _kernel as kernel

        _kernel = kernel
    return _kernel


def warm(arm: ArmModel) -> None:
    """Import the kernel and load its compiled code (numba's cache) now, not at the first frame."""
    solve_fast(arm, (0.0, 0.3, 0.1), arm.zero_pose_deg)


def solve_batch(arm: ArmModel, targets_m, prev_deg=None, pitch_deg: float = 0.0):
    """Fused kernel over N targets: (joints (N, 4) with NaN rows where none, reason codes (N,) int8).

    Same branches, checks and choice as solve(); reason code i means REASONS[i] (0: solved).
    """
    t = np.ascontiguousarray(np.atleast_2d(np.asarray(targets_m, dtype=np.float64)))
    n = t.shape[0]
    if prev_deg is None:
        prev = np.empty((n, 4))
        prev[:] = arm.zero_pose_deg
        has_prev = False
    else:
        prev = np.ascontiguousarray(np.broadcast_to(np.asarray(prev_deg, dtype=np.float64), (n, 4)))
        has_prev = True
    out = np.empty((n, 4))
    codes = np.empty(n, dtype=np.int8)
    k = _compiled()
    k.solve_many(t, prev, has_prev, kernel_params(arm, pitch_deg), out, codes)
    return out, codes


def kernel_params(arm: ArmModel, pitch_deg: float = 0.0) -> Any:
    """The kernel's parameter vector for this arm and pitch, kept on the arm itself.

    ArmModel is frozen, so the vector made from its own link lengths and limits stays right for as long as
    the instance lives and dies with it; a cache keyed by id(arm) handed a new arm at a freed arm's address
    the old link lengths. dataclasses.replace() makes a new instance with an empty cache.
    """
    cache = arm.__dict__.get("_ik_kernel_params")
    if cache is None:
        cache = {}
        object.__setattr__(arm, "_ik_kernel_params", cache)  # frozen: the cache is not a field
    p = cache.get(pitch_deg)
    if p is None:
        p = cache[pitch_deg] = _compiled().params(arm, pitch_deg, FK_TOLERANCE_M)
    return p


def solve_fast(arm: ArmModel, target_m, prev_deg=None, pitch_deg: float = 0.0):
    """One target per frame through the compiled kernel: (joints_deg (4,) or None, reason or None)."""
    k = _kernel or _compiled()
    p = kernel_params(arm, pitch_deg)
    out = np.empty(4)
    if prev_deg is None:
        code = k.solve_one(float(target_m[0]), float(target_m[1]), float(target_m[2]), p[-4:], False, p, out)
    else:
        pv = np.asarray(prev_deg, dtype=np.float64)
        code = k.solve_one(float(target_m[0]), float(target_m[1]), float(target_m[2]), pv, True, p, out)
    if code:
        return None, REASONS[code]
    return out, None
