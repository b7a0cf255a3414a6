"""Keep-out volumes: the arm's links as sampled capsules against axis-aligned boxes and the ground.

The arm is the chain of eq. (1): the shoulder at (0, 0, d1), then a1, a2, a3 in the vertical plane at the
waist angle theta1 (the plane of joints 2-4, since alpha1 = 90 deg and alpha2..4 = 0). Beyond frame {4}
the gripper's jaws reach `GRIPPER_REACH_M` further along the end link. Points are sampled every
`SAMPLE_STEP_M` along each segment and inflated by the configured link radius.
"""

from __future__ import annotations

import math

import numpy as np

from palmpick.arm import motion
from palmpick.arm.model import ArmModel
from palmpick.control import _keepout_kernel as _kernel
from palmpick.control.safety_config import SafetyConfig

GRIPPER_REACH_M = 0.035  # the jaws' tips beyond frame {4} (robots/sim builds them this long)
SAMPLE_STEP_M = 0.02
MOTION_STEP_DEG = 2.0  # a motion is checked at poses this far apart (largest joint change)


class KeepOut:
    """Checks poses and motions of one arm against the [safety] boxes and ground."""

    def __init__(self, arm: ArmModel, cfg: SafetyConfig) -> None:
        self.arm = arm
        self.radius = cfg.link_radius_m
        self.ground_z = cfg.ground_z_m
        self.names = [b.name for b in cfg.keepout]
        self.motion_step_deg = MOTION_STEP_DEG
        if cfg.keepout:
            self._lo = np.array([b.min_m for b in cfg.keepout]) - self.radius
            self._hi = np.array([b.max_m for b in cfg.keepout]) + self.radius
        else:
            self._lo = self._hi = np.zeros((0, 3))
        self._lo = np.ascontiguousarray(self._lo, dtype=np.float64)
        self._hi = np.ascontiguousarray(self._hi, dtype=np.float64)
        self._offsets = np.radians(np.array([r.theta_offset_deg for r in arm.dh], dtype=np.float64))
        lengths = [arm.a1, arm.a2, arm.a3, GRIPPER_REACH_M]
        # fractions along each of the 4 segments: (segment index, fraction)
        seg, frac = [], []
        for i, length in enumerate(lengths):
            n = max(1, math.ceil(length / SAMPLE_STEP_M))
            for k in range(n + 1):
                seg.append(i)
                frac.append(k / n)
        self._seg = np.array(seg, dtype=np.int64)
        self._frac = np.array(frac, dtype=np.float64)
        self._lengths = np.array(lengths)

    def points(self, joints_deg) -> np.ndarray:
        """(M, 3) sample points on the links (metres, frame {0}) for one pose or (K, 4) poses -> (K, M, 3)."""
        q = np.radians(np.asarray(joints_deg, dtype=float)) + self._offsets
        single = q.ndim == 1
        q = np.atleast_2d(q)
        # cumulative planar angles of the 4 segments: theta2, theta23, theta234 and the jaws along theta234
        c2 = q[:, 1]
        c23 = c2 + q[:, 2]
        c234 = c23 + q[:, 3]
        cum = np.stack([c2, c23, c234, c234], axis=1)
        dr = self._lengths * np.cos(cum)  # (K, 4)
        dz = self._lengths * np.sin(cum)
        r0 = np.cumsum(dr, axis=1) - dr  # where each segment starts
        z0 = np.cumsum(dz, axis=1) - dz + self.arm.d1
        r = r0[:, self._seg] + self._frac * dr[:, self._seg]
        z = z0[:, self._seg] + self._frac * dz[:, self._seg]
        t1 = q[:, 0:1]
        pts = np.stack([np.cos(t1) * r, np.sin(t1) * r, z], axis=-1)
        return pts[0] if single else pts

    def violations(self, poses) -> list[str | None]:
        """For each of (K, 4) poses, the name of the first volume it enters, or None (compiled kernel)."""
        q = np.ascontiguousarray(np.atleast_2d(np.asarray(poses, dtype=np.float64)))
        out = np.empty(q.shape[0], dtype=np.int64)
        _kernel.violations(
            q, self._offsets, self._lengths, self._seg, self._frac, self.arm.d1,
            self.ground_z + self.radius, self._lo, self._hi, out,
        )  # fmt: skip
        return [None if c < 0 else ("ground" if c == 0 else self.names[c - 1]) for c in out]

    def violation(self, joints_deg) -> str | None:
        """Name of the first volume a pose (or any of (K, 4) poses) enters, or None."""
        return next((v for v in self.violations(np.atleast_2d(joints_deg)) if v is not None), None)

    def motion_poses(self, start_deg, end_deg, speed_deg_s: float | None = None) -> np.ndarray:
        """The path of a move as poses at most MOTION_STEP_DEG apart, both ends included.

        The servos move synchronised (arm/motion.py, the one motion model of the firmware, the direct bus
        and the simulator): each joint at its share of the slowest joint's time, rounded to the Moving
        Speed register's unit, so the path is the straight line in joint space up to that rounding.
        speed_deg_s is the speed the move is sent at (None: the servos' top speeds).
        """
        speeds = motion.servo_speeds(self.arm, start_deg, end_deg, speed_deg_s)
        return motion.path(start_deg, end_deg, speeds, self.motion_step_deg)

    def motion_violation(self, start_deg, end_deg, speed_deg_s: float | None = None) -> str | None:
        return self.violation(self.motion_poses(start_deg, end_deg, speed_deg_s))
