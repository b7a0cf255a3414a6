"""The simulated orchard: fruit on stalks at seeded places inside the working region, leaves, tree, basket.

Everything is in the robot base frame {0} (metres). The working region is the paper's sector ring
(Fig. 10, 2.8.1): waist 30..150 deg, r 0.24..0.44 m, z -0.09..0.27 m. Fruit go somewhat inside it so the
synthetic operator can reach them, each reachable by the IK with a level gripper, apart from each other
so the jaws never close on two at once; some hang behind a leaf as seen from the operator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from palmpick.config import RobotConfig


@dataclass(frozen=True)
class Fruit:
    name: str
    position_m: tuple[float, float, float]  # centre of the fruit when hanging at rest
    radius_m: float
    stalk_m: float  # stalk length above the fruit's top
    behind_leaf: bool


@dataclass(frozen=True)
class Leaf:
    position_m: tuple[float, float, float]
    size_m: tuple[float, float, float]
    yaw_deg: float


@dataclass(frozen=True)
class Basket:
    centre_m: tuple[float, float]  # x, y of the basket's centre
    inner_m: float  # inner side of the square basket
    height_m: float
    floor_z_m: float  # the ground in frame {0}

    def contains(self, p) -> bool:
        x, y, z = p
        h = self.inner_m / 2
        cx, cy = self.centre_m
        return abs(x - cx) < h and abs(y - cy) < h and self.floor_z_m <= z < self.floor_z_m + self.height_m


@dataclass(frozen=True)
class Scene:
    fruits: tuple[Fruit, ...]
    leaves: tuple[Leaf, ...]
    basket: Basket
    ground_z_m: float
    trunk_m: tuple[float, float]  # x, y of the trunk
    seed: int = 0
    extras: dict = field(default_factory=dict)


# Where fruit may hang: inside the sector ring with a margin (deg, m, m).
FRUIT_THETA_DEG = (45.0, 135.0)
FRUIT_R_M = (0.28, 0.40)
FRUIT_Z_M = (-0.04, 0.22)
FRUIT_RADIUS_M = (0.026, 0.030)  # a mandarin
MIN_SEPARATION_M = 0.11
READY_CLEARANCE_M = 0.09


def _reachable(cfg: RobotConfig, p: np.ndarray, keepout) -> bool:
    """The arm can take it: a level-gripper IK solution inside the limits (with room) and out of keep-out."""
    from palmpick.arm.selection import solve

    res = solve(cfg.arm, p)
    if res.joints_deg is None:
        return False
    lim = cfg.arm.limits_deg
    m = cfg.safety.limit_margin_deg + 1.0
    q = res.joints_deg
    inside = bool(np.all(q >= lim[:, 0] + m) and np.all(q <= lim[:, 1] - m))
    return inside and keepout.violation(q) is None


def make_scene(cfg: RobotConfig, n_fruits: int, seed: int) -> Scene:
    """Seeded placement; raises ValueError when n_fruits cannot be placed apart inside the region."""
    if not 0 <= n_fruits <= 40:
        raise ValueError(f"fruits must be 0..40, got {n_fruits}")
    rng = np.random.default_rng(seed)
    from palmpick.mapping import Mapper

    # the ready pose (the box centre's point) is where the arm waits: no fruit in its way there
    ready = np.asarray(Mapper(cfg.mapping).centre_target())
    from palmpick.control.keepout import KeepOut

    keepout = KeepOut(cfg.arm, cfg.safety)
    fruits: list[Fruit] = []
    tries = 0
    while len(fruits) < n_fruits:
        tries += 1
        if tries > 20_000:
            raise ValueError(
                f"could not place {n_fruits} fruit {MIN_SEPARATION_M} m apart in the working region"
            )
        th = math.radians(rng.uniform(*FRUIT_THETA_DEG))
        r = rng.uniform(*FRUIT_R_M)
        z = rng.uniform(*FRUIT_Z_M)
        p = np.array([r * math.cos(th), r * math.sin(th), z])
        if any(np.linalg.norm(p - np.array(f.position_m)) < MIN_SEPARATION_M for f in fruits):
            continue
        if np.linalg.norm(p - ready) < READY_CLEARANCE_M:
            continue
        if not _reachable(cfg, p, keepout):
            continue
        radius = float(rng.uniform(*FRUIT_RADIUS_M))
        fruits.append(
            Fruit(
                name=f"fruit{len(fruits)}",
                position_m=(float(p[0]), float(p[1]), float(p[2])),
                radius_m=radius,
                stalk_m=float(rng.uniform(0.04, 0.07)),
                behind_leaf=bool(rng.random() < 0.3),
            )
        )
    leaves: list[Leaf] = []
    for f in fruits:
        fx, fy, fz = f.position_m
        d = math.hypot(fx, fy)
        ux, uy = fx / d, fy / d
        if f.behind_leaf:
            # a leaf between the operator (at the base, looking out) and the fruit, a little below its top
            off = f.radius_m + 0.03
            leaves.append(
                Leaf(
                    (fx - ux * off, fy - uy * off, fz + 0.01),
                    (0.035, 0.004, 0.02),
                    math.degrees(math.atan2(uy, ux)) + 90,
                )
            )
        for _ in range(2):
            a = rng.uniform(0, 2 * math.pi)
            leaves.append(
                Leaf(
                    (
                        fx + 0.06 * math.cos(a) + ux * 0.04,
                        fy + 0.06 * math.sin(a) + uy * 0.04,
                        fz + rng.uniform(0.03, 0.1),
                    ),
                    (0.03, 0.003, 0.015),
                    float(rng.uniform(0, 180)),
                )
            )
    ground = cfg.safety.ground_z_m
    basket_box = cfg.safety.box("basket")
    if basket_box is not None:
        # the basket sits inside its keep-out box (which adds room for the rim and the jaws)
        cx = (basket_box.min_m[0] + basket_box.max_m[0]) / 2
        cy = (basket_box.min_m[1] + basket_box.max_m[1]) / 2
        inner = (
            min(basket_box.max_m[0] - basket_box.min_m[0], basket_box.max_m[1] - basket_box.min_m[1]) - 0.03
        )
        height = basket_box.max_m[2] - 0.01 - ground
    else:
        cx, cy, inner, height = 0.30, 0.05, 0.2, 0.15
    return Scene(
        fruits=tuple(fruits),
        leaves=tuple(leaves),
        basket=Basket((cx, cy), inner, height, ground),
        ground_z_m=ground,
        trunk_m=(0.0, 0.62),
        seed=seed,
    )
