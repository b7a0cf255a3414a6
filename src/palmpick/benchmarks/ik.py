"""IK speed and accuracy: palmpick (batch and one target at a time, with every branch, the FK check and the
four-step choice) against roboticstoolbox-python's ik_LM (C++) and ikine_LM, and ikpy, on the same random
reachable targets, position only.
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np

from palmpick.arm.kinematics import fk
from palmpick.arm.model import ArmModel
from palmpick.arm.selection import solve_batch, solve_fast

log = logging.getLogger(__name__)
SUCCESS_MM = 0.01  # a peer's answer counts as a success when FK lands within 10 um of the target


def random_reachable_targets(arm: ArmModel, n: int, seed: int = 1) -> np.ndarray:
    """Targets that the paper's rules can reach: FK of random level-gripper postures inside every limit."""
    rng = np.random.default_rng(seed)
    out = []
    lim = arm.limits_deg
    while sum(len(o) for o in out) < n:
        q = np.column_stack(
            [
                rng.uniform(*arm.waist_range_deg, 4 * n),
                rng.uniform(max(0, lim[1, 0]) + 1, min(180, lim[1, 1]) - 1, 4 * n),
                rng.uniform(max(-arm.theta3_max_deg, lim[2, 0]) + 1, min(0, lim[2, 1]) - 1, 4 * n),
                np.zeros(4 * n),
            ]
        )
        q[:, 3] = -q[:, 1] - q[:, 2]
        q = q[(q[:, 3] > lim[3, 0] + 1) & (q[:, 3] < lim[3, 1] - 1)]
        out.append(fk(arm, q))
    return np.concatenate(out)[:n]


def _timeit(fn, repeat: int = 5) -> float:
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def bench_palmpick(arm: ArmModel, targets: np.ndarray, n_single: int) -> dict:
    solve_batch(arm, targets[:10])  # compile / load the cached kernel
    solve_fast(arm, targets[0])
    batch_s = _timeit(lambda: solve_batch(arm, targets))
    joints, codes = solve_batch(arm, targets)
    err = np.linalg.norm(fk(arm, joints) - targets, axis=1)
    singles = targets[:n_single]

    def one_by_one():
        prev = None
        for t in singles:
            q, _ = solve_fast(arm, t, prev)
            prev = q

    single_s = _timeit(one_by_one, 3)
    return {
        "batch_us": batch_s / len(targets) * 1e6,
        "single_us": single_s / len(singles) * 1e6,
        "max_err_mm": float(np.nanmax(err) * 1000.0),
        "solved": float(np.mean(codes == 0)),
    }


def _peer_result(errors_m: list[float], seconds: float) -> dict:
    e = np.array(errors_m)
    return {
        "us": seconds / len(e) * 1e6,
        "success": float(np.mean(e * 1000.0 <= SUCCESS_MM)),
        "max_err_mm": float(np.max(e) * 1000.0),
        "targets": len(e),
    }


def _rtb_robot(arm: ArmModel):
    from roboticstoolbox import DHRobot, RevoluteDH

    return DHRobot(
        [
            RevoluteDH(d=r.d, a=r.a, alpha=math.radians(r.alpha_deg), offset=math.radians(r.theta_offset_deg))
            for r in arm.dh
        ],
        name="palmpick-arm",
    )


def bench_rtb(arm: ArmModel, targets: np.ndarray, method: str, tol: float | None = 1e-12) -> dict:
    """tol=1e-12 bounds the residual to ~1.4 um so an answer can meet SUCCESS_MM; rtb's default (1e-6) stops
    at ~1.4 mm. tol=None runs the default, reported beside it."""
    from spatialmath import SE3

    robot = _rtb_robot(arm)
    q0 = np.radians(arm.zero_pose_deg)
    mask = [1, 1, 1, 0, 0, 0]  # position only
    poses = [SE3(*t) for t in targets]
    arrays = [p.A for p in poses]
    kw = {} if tol is None else {"tol": tol}
    errs = []
    t0 = time.perf_counter()
    if method == "ik_LM":
        sols = [robot.ik_LM(T, q0=q0, mask=mask, **kw).q for T in arrays]
    else:
        sols = [robot.ikine_LM(p, q0=q0, mask=mask, **kw).q for p in poses]
    seconds = time.perf_counter() - t0
    for q, t in zip(sols, targets, strict=True):
        errs.append(float(np.linalg.norm(fk(arm, np.degrees(q)) - t)))
    return _peer_result(errs, seconds)


def _ikpy_chain(arm: ArmModel):
    from ikpy.chain import Chain
    from ikpy.link import OriginLink, URDFLink

    # standard D-H as URDF: joint i+1's origin is Tz(d_i) Tx(a_i) Rx(alpha_i) of row i
    links = [OriginLink()]
    prev = None
    for i, row in enumerate(arm.dh):
        trans = [0.0, 0.0, 0.0] if prev is None else [prev.a, 0.0, prev.d]
        rpy = [0.0, 0.0, 0.0] if prev is None else [math.radians(prev.alpha_deg), 0.0, 0.0]
        links.append(
            URDFLink(name=f"j{i + 1}", origin_translation=trans, origin_orientation=rpy, rotation=[0, 0, 1])
        )
        prev = row
    links.append(
        URDFLink(
            name="tool",
            origin_translation=[prev.a, 0.0, prev.d],
            origin_orientation=[math.radians(prev.alpha_deg), 0, 0],
            joint_type="fixed",
        )
    )
    return Chain(links, active_links_mask=[False, True, True, True, True, False])


def bench_ikpy(arm: ArmModel, targets: np.ndarray) -> dict:
    chain = _ikpy_chain(arm)
    q0 = np.concatenate([[0.0], np.radians(arm.zero_pose_deg), [0.0]])
    errs = []
    t0 = time.perf_counter()
    sols = [chain.inverse_kinematics(target_position=t, initial_position=q0) for t in targets]
    seconds = time.perf_counter() - t0
    for q, t in zip(sols, targets, strict=True):
        errs.append(float(np.linalg.norm(fk(arm, np.degrees(q[1:5])) - t)))
    return _peer_result(errs, seconds)


def run(arm: ArmModel, n_batch: int = 200_000, n_single: int = 20_000, n_peer: int = 200) -> dict:
    targets = random_reachable_targets(arm, n_batch)
    result = {"targets": n_batch, "palmpick": bench_palmpick(arm, targets, n_single), "peers": {}}
    peer_targets = targets[:n_peer]
    for name, fn, n in [
        ("roboticstoolbox.ik_LM", lambda t: bench_rtb(arm, t, "ik_LM"), n_peer),
        ("roboticstoolbox.ik_LM(default tol)", lambda t: bench_rtb(arm, t, "ik_LM", None), n_peer),
        ("roboticstoolbox.ikine_LM", lambda t: bench_rtb(arm, t, "ikine_LM"), max(20, n_peer // 4)),
        ("ikpy", lambda t: bench_ikpy(arm, t), max(20, n_peer // 8)),
    ]:
        try:
            result["peers"][name] = fn(peer_targets[:n])
        except ImportError as exc:
            # a missing peer is reported as missing, never as a number
            result["peers"][name] = {"error": f"not installed: {exc}"}
    timed = {k: v["us"] for k, v in result["peers"].items() if "us" in v}
    if timed:
        # against the fastest peer whatever its accuracy (the conservative ratio)
        fastest = min(timed, key=timed.get)
        result["ratios"] = {
            "fastest_peer": fastest,
            "batch_vs_fastest_peer": timed[fastest] / result["palmpick"]["batch_us"],
            "single_vs_fastest_peer": timed[fastest] / result["palmpick"]["single_us"],
        }
    return result
