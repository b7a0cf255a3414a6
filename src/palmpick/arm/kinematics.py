"""Forward kinematics (eq. 1) and closed-form inverse kinematics (eqs. 6-19) of the paper's arm.

Every branch is returned: theta1 = atan2(py, px) and theta1 + pi with the reach negated (eq. 6, i = 0 and
i = +-1), each with theta3 = +-arccos(c3) (eqs. 11-13), theta2 from s2/c2 (eqs. 15-16 as corrected in
docs/paper-notes.md) and theta4 = theta234 - theta2 - theta3 for a requested gripper pitch theta234 (0 keeps
the gripper level, eq. 22). The choice among branches is selection.py's job.

Each closed form is written once, over a namespace `xp` that is either `math` (one target, plain floats) or
numpy (arrays): both spell cos, sin, sqrt, atan2, radians and degrees alike. So one target, as `palmpick ik`
solves it, is computed with plain floats and never imports numpy (most of the command's start-up time);
the array forms import it where they make arrays.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, NamedTuple

from palmpick.arm.model import ArmModel

if TYPE_CHECKING:
    import numpy as np

C3_ROUNDING = 1e-12  # |c3| up to 1 + this is a boundary target (theta3 = 0 or 180), not out of reach
BRANCHES = ("atan2/theta3-", "atan2/theta3+", "atan2+pi/theta3-", "atan2+pi/theta3+")


def _wrap(angle: Any) -> Any:
    # a float or an array alike: % is the divisor-signed modulo in Python and numpy; -180 becomes 180
    w = (angle + 180.0) % 360.0 - 180.0
    return w + 360.0 * (w == -180.0)


def wrap_deg(angle):
    """Wrap degrees into (-180, 180]: a float for a number, an array for an array."""
    if isinstance(angle, int | float):  # numpy's float64 is a float
        return float(_wrap(float(angle)))
    import numpy as np

    w = _wrap(np.asarray(angle, dtype=float))
    return float(w) if w.ndim == 0 else w


def dh_transform(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """Standard D-H link transform Rz(theta) Tz(d) Tx(a) Rx(alpha), radians."""
    import numpy as np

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
    import numpy as np

    T = np.eye(4)
    for row, q in zip(arm.dh, joints_deg, strict=True):
        T = T @ dh_transform(
            math.radians(q + row.theta_offset_deg), row.d, row.a, math.radians(row.alpha_deg)
        )
    return T


def frame_origins(arm: ArmModel, joints_deg) -> np.ndarray:
    """(5, 3) origins of frames {0}..{4} (T01, T01 T12, ...): the polyline a posture draws."""
    import numpy as np

    T = np.eye(4)
    pts = [T[:3, 3].copy()]
    for row, q in zip(arm.dh, joints_deg, strict=True):
        T = T @ dh_transform(
            math.radians(q + row.theta_offset_deg), row.d, row.a, math.radians(row.alpha_deg)
        )
        pts.append(T[:3, 3].copy())
    return np.asarray(pts)


def _fk(arm: ArmModel, t1: Any, t2: Any, t3: Any, t4: Any, xp: Any) -> tuple[Any, Any, Any]:
    """Eq. (1)'s closed form: the origin of frame {4} from the D-H angles in radians, offsets added."""
    t23 = t2 + t3
    t234 = t23 + t4
    reach = arm.a3 * xp.cos(t234) + arm.a2 * xp.cos(t23) + arm.a1 * xp.cos(t2)
    z = arm.a3 * xp.sin(t234) + arm.a2 * xp.sin(t23) + arm.a1 * xp.sin(t2) + arm.d1
    return xp.cos(t1) * reach, xp.sin(t1) * reach, z


def fk_point(arm: ArmModel, joints_deg) -> tuple[float, float, float]:
    """fk() of one posture (4 numbers) with plain floats."""
    t1, t2, t3, t4 = (
        math.radians(q) + math.radians(r.theta_offset_deg) for q, r in zip(joints_deg, arm.dh, strict=True)
    )
    return _fk(arm, t1, t2, t3, t4, math)


def fk(arm: ArmModel, joints_deg) -> np.ndarray:
    """Origin of frame {4} in frame {0} (metres) by eq. (1)'s closed form; works on (..., 4) arrays."""
    import numpy as np

    q = np.radians(np.asarray(joints_deg, dtype=float))
    q = q + np.radians([r.theta_offset_deg for r in arm.dh])
    return np.stack(_fk(arm, q[..., 0], q[..., 1], q[..., 2], q[..., 3], np), axis=-1)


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


class Branch(NamedTuple):
    name: str
    joints_deg: tuple[float, float, float, float] | None  # None when this branch cannot reach the target
    c3: float


def _elbow(arm: ArmModel, px: Any, py: Any, pz: Any, theta1_deg: Any, phi: float, xp: Any) -> tuple:
    """Eqs. (7)-(11) for one waist angle: the wrist's target (A, B) in the arm's plane and c3 = cos(theta3)."""
    t1 = xp.radians(theta1_deg)
    reach = px * xp.cos(t1) + py * xp.sin(t1)  # left side of eq. (7)
    A = reach - arm.a3 * math.cos(phi)
    B = pz - arm.d1 - arm.a3 * math.sin(phi)
    c3 = (A * A + B * B - arm.a1**2 - arm.a2**2) / (2.0 * arm.a1 * arm.a2)  # eq. (11)
    return A, B, c3


def _joints(
    arm: ArmModel, theta1_deg: Any, A: Any, B: Any, c3: Any, sign: float, phi: float, xp: Any
) -> tuple[Any, Any, Any, Any]:
    """Eqs. (12)-(16) and (22) for one elbow sign and c3 in [-1, 1]: the four D-H angles in degrees."""
    s3 = sign * xp.sqrt(1.0 - c3 * c3)  # eq. (12); |c3| <= 1 keeps 1 - c3^2 >= 0 in floating point too
    k1 = arm.a2 * c3 + arm.a1
    k2 = arm.a2 * s3
    # eqs. (15)-(16), corrected: from eqs. (7), (8), (14)
    theta2 = xp.atan2(k1 * B - k2 * A, k1 * A + k2 * B)
    theta3 = xp.atan2(s3, c3)
    theta4 = phi - theta2 - theta3  # theta234 = phi; phi = 0 gives eq. (22)
    o1, o2, o3, o4 = (r.theta_offset_deg for r in arm.dh)
    return (
        _wrap(theta1_deg) - o1,
        xp.degrees(theta2) - o2,
        xp.degrees(theta3) - o3,
        _wrap(xp.degrees(theta4)) - o4,
    )


def ik_branches(
    arm: ArmModel, target_m, pitch_deg: float = 0.0, theta1_fallback_deg: float = 90.0
) -> list[Branch]:
    """All four closed-form branches for one target (plain floats, exact, with nothing rejected yet)."""
    px, py, pz = (float(v) for v in target_m)
    phi = math.radians(pitch_deg)
    base = theta1_base(arm, px, py, theta1_fallback_deg)
    out: list[Branch] = []
    for k, theta1 in enumerate((base, base + 180.0)):
        A, B, c3 = _elbow(arm, px, py, pz, theta1, phi, math)
        if 1.0 < abs(c3) <= 1.0 + C3_ROUNDING:
            c3 = math.copysign(1.0, c3)  # a fully stretched or folded target, lost to rounding
        for j, sign in enumerate((-1.0, 1.0)):
            name = BRANCHES[2 * k + j]
            if not -1.0 <= c3 <= 1.0:
                out.append(Branch(name, None, c3))
            else:
                out.append(Branch(name, _joints(arm, theta1, A, B, c3, sign, phi, math), c3))
    return out


def ik_branches_batch(arm: ArmModel, targets_m, pitch_deg: float = 0.0) -> np.ndarray:
    """All four branches for N targets, vectorised with numpy: (N, 4 branches, 4 joints), NaN if unreachable."""
    import numpy as np

    p = np.atleast_2d(np.asarray(targets_m, dtype=float))
    px, py, pz = p[:, 0], p[:, 1], p[:, 2]
    phi = math.radians(pitch_deg)
    base = np.degrees(np.arctan2(py, px))
    if arm.snap_theta1:
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(px != 0.0, py / px, np.copysign(np.inf, py))
        base = np.where(np.abs(ratio) >= arm.t_pi, np.where(ratio >= 0, 90.0, -90.0), base)
    base = np.where((np.abs(px) < 1e-15) & (np.abs(py) < 1e-15), 90.0, base)
    out = np.full((p.shape[0], 4, 4), np.nan)
    for k in range(2):
        theta1 = base + 180.0 * k
        A, B, c3 = _elbow(arm, px, py, pz, theta1, phi, np)
        ok = np.abs(c3) <= 1.0 + C3_ROUNDING
        c3 = np.clip(c3, -1.0, 1.0)
        for j, sign in enumerate((-1.0, 1.0)):
            q = np.stack(_joints(arm, theta1, A, B, c3, sign, phi, np), -1)
            out[:, 2 * k + j, :] = np.where(ok[:, None], q, np.nan)
    return out
