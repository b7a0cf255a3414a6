"""Forward kinematics (eq. 1) and closed-form inverse kinematics (eqs. 6-19) of the paper's arm.

Every branch is returned: theta1 = atan2(py, px) and theta1 + pi with the reach negated (eq. 6, i = 0 and
i = +-1), each with theta3 = +-arccos(c3) (eqs. 11-13), theta2 from s2/c2 (eqs. 15-16 as corrected in
docs/paper-notes.md) and theta4 = theta234 - theta2 - theta3 for a requested gripper pitch theta234 (0 keeps
the gripper level, eq. 22). The choice among branches is selection.py's job.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from palmpick.arm.model import ArmModel

C3_ROUNDING = 1e-12  # |c3| up to 1 + this is a boundary target (theta3 = 0 or 180), not out of reach
BRANCHES = ("atan2/theta3-", "atan2/theta3+", "atan2+pi/theta3-", "atan2+pi/theta3+")


def wrap_deg(angle):
    """Wrap degrees into (-180, 180]."""
    w = np.mod(np.asarray(angle, dtype=float) + 180.0, 360.0) - 180.0
    w = np.where(w == -180.0, 180.0, w)
    return float(w) if np.ndim(w) == 0 else w


def dh_transform(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """Standard D-H link transform Rz(theta) Tz(d) Tx(a) Rx(alpha), radians."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def fk_matrix(arm: ArmModel, joints_deg) -> np.ndarray:
    """T04 as the product T01 T12 T23 T34 of the config's D-H rows (the generic path)."""
    T = np.eye(4)
    for row, q in zip(arm.dh, joints_deg, strict=True):
        T = T @ dh_transform(
            math.radians(q + row.theta_offset_deg), row.d, row.a, math.radians(row.alpha_deg)
        )
    return T


def frame_origins(arm: ArmModel, joints_deg) -> np.ndarray:
    """(5, 3) origins of frames {0}..{4} (T01, T01 T12, ...): the polyline a posture draws."""
    T = np.eye(4)
    pts = [T[:3, 3].copy()]
    for row, q in zip(arm.dh, joints_deg, strict=True):
        T = T @ dh_transform(
            math.radians(q + row.theta_offset_deg), row.d, row.a, math.radians(row.alpha_deg)
        )
        pts.append(T[:3, 3].copy())
    return np.asarray(pts)


def fk(arm: ArmModel, joints_deg) -> np.ndarray:
    """Origin of frame {4} in frame {0} (metres) by eq. (1)'s closed form; works on (..., 4) arrays."""
    q = np.radians(np.asarray(joints_deg, dtype=float))
    q = q + np.radians([r.theta_offset_deg for r in arm.dh])
    t1, t2, t3, t4 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    t23 = t2 + t3
    t234 = t23 + t4
    reach = arm.a3 * np.cos(t234) + arm.a2 * np.cos(t23) + arm.a1 * np.cos(t2)
    z = arm.a3 * np.sin(t234) + arm.a2 * np.sin(t23) + arm.a1 * np.sin(t2) + arm.d1
    return np.stack([np.cos(t1) * reach, np.sin(t1) * reach, z], axis=-1)


def theta1_base(arm: ArmModel, px: float, py: float, fallback_deg: float = 90.0) -> float:
    """Eq. (6): the waist angle of the direct branch, in degrees.

    atan2 covers every quadrant and needs no threshold. With snap_theta1 (the paper's rule) the waist snaps to
    +-90 deg once |py/px| >= t_pi; that only avoided dividing by px ~ 0 and costs up to 4.4 mm at r = 0.44 m.
    On the z0 axis the waist is free: the fallback (the previous waist angle, or the sector's centre) is used.
    """
    if abs(px) < 1e-15 and abs(py) < 1e-15:
        return fallback_deg
    if arm.snap_theta1 and (px == 0.0 or abs(py / px) >= arm.t_pi):
        return 90.0 if (py / px if px != 0.0 else py) >= 0 else -90.0
    return math.degrees(math.atan2(py, px))


@dataclass(frozen=True)
class Branch:
    name: str
    joints_deg: np.ndarray | None  # None when this branch cannot reach the target
    c3: float


def ik_branches(
    arm: ArmModel, target_m, pitch_deg: float = 0.0, theta1_fallback_deg: float = 90.0
) -> list[Branch]:
    """All four closed-form branches for one target (scalar path, exact, with nothing rejected yet)."""
    px, py, pz = (float(v) for v in target_m)
    phi = math.radians(pitch_deg)
    base = theta1_base(arm, px, py, theta1_fallback_deg)
    out: list[Branch] = []
    for k, theta1 in enumerate((base, base + 180.0)):
        t1 = math.radians(theta1)
        reach = px * math.cos(t1) + py * math.sin(t1)  # left side of eq. (7)
        A = reach - arm.a3 * math.cos(phi)
        B = pz - arm.d1 - arm.a3 * math.sin(phi)
        c3 = (A * A + B * B - arm.a1**2 - arm.a2**2) / (2.0 * arm.a1 * arm.a2)  # eq. (11)
        if 1.0 < abs(c3) <= 1.0 + C3_ROUNDING:
            c3 = math.copysign(1.0, c3)  # a fully stretched or folded target, lost to rounding
        for j, sign in enumerate((-1.0, 1.0)):
            name = BRANCHES[2 * k + j]
            if not -1.0 <= c3 <= 1.0:
                out.append(Branch(name, None, c3))
                continue
            s3 = sign * math.sqrt(max(0.0, 1.0 - c3 * c3))  # eq. (12)
            k1 = arm.a2 * c3 + arm.a1
            k2 = arm.a2 * s3
            # eqs. (15)-(16), corrected: from eqs. (7), (8), (14)
            theta2 = math.atan2(k1 * B - k2 * A, k1 * A + k2 * B)
            theta3 = math.atan2(s3, c3)
            theta4 = phi - theta2 - theta3  # theta234 = phi; phi = 0 gives eq. (22)
            q = np.array(
                [
                    wrap_deg(theta1),
                    math.degrees(theta2),
                    math.degrees(theta3),
                    wrap_deg(math.degrees(theta4)),
                ]
            )
            q -= np.array([r.theta_offset_deg for r in arm.dh])
            out.append(Branch(name, q, c3))
    return out


def ik_branches_batch(arm: ArmModel, targets_m, pitch_deg: float = 0.0) -> np.ndarray:
    """All four branches for N targets, vectorised with numpy: (N, 4 branches, 4 joints), NaN if unreachable."""
    p = np.atleast_2d(np.asarray(targets_m, dtype=float))
    px, py, pz = p[:, 0], p[:, 1], p[:, 2]
    phi = math.radians(pitch_deg)
    base = np.arctan2(py, px)
    if arm.snap_theta1:
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(px != 0.0, py / px, np.copysign(np.inf, py))
        base = np.where(np.abs(ratio) >= arm.t_pi, np.where(ratio >= 0, np.pi / 2, -np.pi / 2), base)
    base = np.where((np.abs(px) < 1e-15) & (np.abs(py) < 1e-15), np.pi / 2, base)
    out = np.full((p.shape[0], 4, 4), np.nan)
    for k in range(2):
        t1 = base + k * np.pi
        reach = px * np.cos(t1) + py * np.sin(t1)
        A = reach - arm.a3 * math.cos(phi)
        B = pz - arm.d1 - arm.a3 * math.sin(phi)
        c3 = (A * A + B * B - arm.a1**2 - arm.a2**2) / (2.0 * arm.a1 * arm.a2)
        ok = np.abs(c3) <= 1.0 + C3_ROUNDING
        c3c = np.clip(c3, -1.0, 1.0)
        for j, sign in enumerate((-1.0, 1.0)):
            s3 = sign * np.sqrt(1.0 - c3c * c3c)
            k1 = arm.a2 * c3c + arm.a1
            k2 = arm.a2 * s3
            t2 = np.arctan2(k1 * B - k2 * A, k1 * A + k2 * B)
            t3 = np.arctan2(s3, c3c)
            t4 = phi - t2 - t3
            q = np.stack(
                [wrap_deg(np.degrees(t1)), np.degrees(t2), np.degrees(t3), wrap_deg(np.degrees(t4))], -1
            )
            q = q - np.array([r.theta_offset_deg for r in arm.dh])
            out[:, 2 * k + j, :] = np.where(ok[:, None], q, np.nan)
    return out
