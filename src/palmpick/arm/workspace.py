"""The arm's workspace (Fig. 10) and which points of the working sector ring have a solution.

The ring itself (waist 30-150 deg, r 0.24-0.44 m, z -0.09-0.27 m) is the mapping's target region; here it
is only sampled to find the targets with no level-gripper solution (a sliver near r = 0.24 m, z ~ 0.05 m
needs theta3 < -150 deg; the bottom edge needs theta2 ~ 1.6 deg).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from palmpick.arm.kinematics import fk
from palmpick.arm.model import ArmModel
from palmpick.arm.selection import solve_batch

PAPER_RING = {"theta_deg": (30.0, 150.0), "r_m": (0.24, 0.44), "z_m": (-0.09, 0.27)}


@dataclass(frozen=True)
class Workspace:
    top_xy: np.ndarray  # (N, 2) reachable points seen from above
    section_rz: np.ndarray  # (M, 2) reachable (reach, height) in the plane of the waist
    unreachable_rz: np.ndarray  # (K, 2) samples of the working region with no solution
    region_samples: int


def sample(arm: ArmModel, ring: dict = PAPER_RING, n: int = 60, seed: int = 0) -> Workspace:
    rng = np.random.default_rng(seed)
    lim = arm.limits_deg
    # joint-space sampling of level-gripper postures (theta4 = |theta3| - theta2, eq. 22)
    t2 = rng.uniform(max(0.0, lim[1, 0]), min(180.0, lim[1, 1]), 20000)
    t3 = rng.uniform(max(-arm.theta3_max_deg, lim[2, 0]), min(0.0, lim[2, 1]), 20000)
    t4 = -t2 - t3
    ok = (t4 >= lim[3, 0]) & (t4 <= lim[3, 1])
    q = np.stack([np.full(ok.sum(), 90.0), t2[ok], t3[ok], t4[ok]], -1)
    p = fk(arm, q)
    section = np.stack([p[:, 1], p[:, 2]], -1)
    wl, wh = arm.waist_range_deg
    waist = np.radians(rng.uniform(wl, wh, len(p)))
    top = np.stack([p[:, 1] * np.cos(waist), p[:, 1] * np.sin(waist)], -1)
    # the working region's cross-section on a grid
    r = np.linspace(ring["r_m"][0], ring["r_m"][1], n)
    z = np.linspace(ring["z_m"][0], ring["z_m"][1], n)
    R, Z = np.meshgrid(r, z)
    targets = np.stack([np.zeros(R.size), R.ravel(), Z.ravel()], -1)
    _, codes = solve_batch(arm, targets)
    bad = codes != 0
    return Workspace(top, section, np.stack([R.ravel()[bad], Z.ravel()[bad]], -1), int(R.size))
