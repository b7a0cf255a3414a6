"""The arm as data: standard D-H rows (eq. 1), joint limits, servos, and calibration.

Joint angles in palmpick are the D-H angles theta1..theta4 of eq. (1). A servo's own angle (0 at its centre
tick) follows from calibration data, GELLO-style: servo_deg = sign * (theta_dh - offset_deg). Zero mode (paper
2.8.2: every servo at 0, the arm straight up) is then theta = offset for every joint.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from palmpick.arm.servos import ServoModel, servo_model
from palmpick.errors import ConfigError
from palmpick.fields import (
    boolean,
    choice,
    integer,
    is_finite_vector,
    number,
    reject_unknown,
    required,
    table,
)

if TYPE_CHECKING:
    import numpy as np

N_JOINTS = 4


def _num(
    raw: Mapping[str, Any],
    key: str,
    field: str,
    default: float | None = None,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
) -> float:
    """raw[key] as a finite number (within palmpick.fields.number's bounds); no default: required."""
    value = required(raw, key, field) if default is None else raw.get(key, default)
    return number(value, f"{field}.{key}", lo=lo, hi=hi, lo_open=lo_open)


def _pair(raw: Mapping[str, Any], key: str, field: str) -> tuple[float, float]:
    value = raw.get(key)
    if not is_finite_vector(value, 2):
        raise ConfigError(f"{field}.{key}", f"must be [low, high] in degrees, got {value!r}")
    lo, hi = (float(v) for v in value)  # is_finite_vector: two numbers
    if lo >= hi:
        raise ConfigError(f"{field}.{key}", f"low {lo} must be below high {hi}")
    return lo, hi


@dataclass(frozen=True)
class DHRow:
    """One standard D-H row: T = Rz(theta + theta_offset) Tz(d) Tx(a) Rx(alpha)."""

    d: float
    a: float
    alpha_deg: float
    theta_offset_deg: float = 0.0

    @classmethod
    def from_dict(cls, raw: Mapping[str, Any], field: str) -> DHRow:
        raw = table(raw, field)
        reject_unknown(raw, {"d", "a", "alpha_deg", "theta_offset_deg"}, field)
        return cls(
            d=_num(raw, "d", field),
            a=_num(raw, "a", field),
            alpha_deg=_num(raw, "alpha_deg", field),
            theta_offset_deg=_num(raw, "theta_offset_deg", field, 0.0),
        )


@dataclass(frozen=True)
class JointSpec:
    name: str
    limits_deg: tuple[float, float]
    servo: ServoModel
    id: int
    offset_deg: float
    sign: int

    @classmethod
    def from_dict(cls, raw: Mapping[str, Any], field: str) -> JointSpec:
        raw = table(raw, field)
        reject_unknown(raw, set(cls.__dataclass_fields__), field)
        name = raw.get("name")
        if not isinstance(name, str) or not name:
            raise ConfigError(f"{field}.name", f"must be a non-empty string, got {name!r}")
        servo_name = raw.get("servo")
        if not isinstance(servo_name, str):
            raise ConfigError(f"{field}.servo", f"must be a servo model name, got {servo_name!r}")
        servo = servo_model(servo_name, f"{field}.servo")
        # Protocol 1.0: ids 0-253, 254 (0xFE) is broadcast
        dxl_id = integer(raw.get("id"), f"{field}.id", lo=0, hi=253, unit="(a Dynamixel id)")
        sign = choice(raw.get("sign", 1), f"{field}.sign", (1, -1))
        spec = cls(
            name=name,
            limits_deg=_pair(raw, "limits_deg", field),
            servo=servo,
            id=dxl_id,
            offset_deg=_num(raw, "offset_deg", field, 0.0),
            sign=int(sign),
        )
        # The D-H limits must be reachable by the servo itself, or the arm would be asked the impossible.
        s_lo, s_hi = servo.angle_range_deg
        for theta in spec.limits_deg:
            s = spec.to_servo_deg(theta)
            if not s_lo - 1e-9 <= s <= s_hi + 1e-9:
                raise ConfigError(
                    f"{field}.limits_deg",
                    f"D-H {theta} deg is servo {s:.1f} deg, outside the {servo.name}'s {s_lo:.1f}..{s_hi:.1f}",
                )
        return spec

    def to_servo_deg(self, theta_dh_deg: float) -> float:
        return self.sign * (theta_dh_deg - self.offset_deg)

    def from_servo_deg(self, servo_deg: float) -> float:
        return self.sign * servo_deg + self.offset_deg

    def to_ticks(self, theta_dh_deg: float) -> int:
        return self.servo.deg_to_ticks(self.to_servo_deg(theta_dh_deg))

    def from_ticks(self, tick: int) -> float:
        return self.from_servo_deg(self.servo.ticks_to_deg(tick))

    @property
    def max_speed_deg_s(self) -> float:
        return self.servo.max_speed_deg_s


@dataclass(frozen=True)
class ArmModel:
    dh: tuple[DHRow, ...]
    joints: tuple[JointSpec, ...]
    theta3_max_deg: float = 150.0
    t_pi: float = 100.0
    snap_theta1: bool = False
    waist_range_deg: tuple[float, float] = (0.0, 180.0)

    @classmethod
    def from_dict(cls, raw: Mapping[str, Any] | None, field: str = "arm") -> ArmModel:
        if not isinstance(raw, Mapping):
            raise ConfigError(field, "missing [arm] table")
        reject_unknown(raw, set(cls.__dataclass_fields__), field)
        dh_raw = raw.get("dh")
        if not isinstance(dh_raw, list) or len(dh_raw) != N_JOINTS:
            raise ConfigError(f"{field}.dh", f"must list {N_JOINTS} D-H rows, got {dh_raw!r}")
        dh = tuple(DHRow.from_dict(r, f"{field}.dh[{i}]") for i, r in enumerate(dh_raw))
        joints_raw = raw.get("joints")
        if not isinstance(joints_raw, list) or len(joints_raw) != N_JOINTS:
            raise ConfigError(f"{field}.joints", f"must list {N_JOINTS} joints")
        joints = tuple(JointSpec.from_dict(j, f"{field}.joints[{i}]") for i, j in enumerate(joints_raw))
        ids = [j.id for j in joints]
        if len(set(ids)) != len(ids):
            raise ConfigError(f"{field}.joints", f"servo ids must differ, got {ids}")
        theta3_max = _num(raw, "theta3_max_deg", field, 150.0, lo=0.0, lo_open=True, hi=180.0)
        t_pi = _num(raw, "t_pi", field, 100.0, lo=0.0, lo_open=True)
        snap = boolean(raw.get("snap_theta1", False), f"{field}.snap_theta1")
        waist = _pair(raw, "waist_range_deg", field) if "waist_range_deg" in raw else (0.0, 180.0)
        # The solver's closed form assumes eq. (1)'s structure: a twist at joint 1 only, planar 2-4.
        if abs(abs(dh[0].alpha_deg) - 90.0) > 1e-9 or any(abs(r.alpha_deg) > 1e-9 for r in dh[1:]):
            raise ConfigError(f"{field}.dh", "the closed-form IK needs alpha = (90, 0, 0, 0) as in eq. (1)")
        if any(abs(r.d) > 1e-12 for r in dh[1:]) or abs(dh[0].a) > 1e-12:
            raise ConfigError(f"{field}.dh", "the closed-form IK needs d2 = d3 = d4 = 0 and a(joint 1) = 0")
        if any(r.a <= 0 for r in dh[1:]):
            raise ConfigError(f"{field}.dh", "link lengths a of joints 2-4 must be positive")
        return cls(
            dh=dh,
            joints=joints,
            theta3_max_deg=theta3_max,
            t_pi=t_pi,
            snap_theta1=snap,
            waist_range_deg=waist,
        )

    # The paper's names: d1, a1 (shoulder-elbow), a2 (elbow-wrist), a3 (wrist-frame {4}).
    @property
    def d1(self) -> float:
        return self.dh[0].d

    @property
    def a1(self) -> float:
        return self.dh[1].a

    @property
    def a2(self) -> float:
        return self.dh[2].a

    @property
    def a3(self) -> float:
        return self.dh[3].a

    # The array forms import numpy where they make an array: reading a config and solving one target
    # (`palmpick ik`) use the plain-float forms and never load it.
    @property
    def limits_deg(self) -> np.ndarray:
        """(4, 2) array of [low, high] D-H limits."""
        import numpy as np

        return np.array([j.limits_deg for j in self.joints])

    @property
    def max_speed_deg_s(self) -> np.ndarray:
        import numpy as np

        return np.array([j.max_speed_deg_s for j in self.joints])

    @property
    def zero_pose(self) -> tuple[float, ...]:
        """Zero mode in D-H degrees: every servo at its zero angle (paper 2.8.2)."""
        return tuple(j.from_servo_deg(0.0) for j in self.joints)

    @property
    def zero_pose_deg(self) -> np.ndarray:
        """zero_pose as an array."""
        import numpy as np

        return np.array(self.zero_pose)

    def to_servo_deg(self, joints_deg: Sequence[float]) -> np.ndarray:
        import numpy as np

        return np.array([j.to_servo_deg(t) for j, t in zip(self.joints, joints_deg, strict=True)])

    def from_servo_deg(self, servo_deg: Sequence[float]) -> np.ndarray:
        import numpy as np

        return np.array([j.from_servo_deg(s) for j, s in zip(self.joints, servo_deg, strict=True)])

    def to_ticks(self, joints_deg: Sequence[float]) -> list[int]:
        return [j.to_ticks(t) for j, t in zip(self.joints, joints_deg, strict=True)]

    def from_ticks(self, ticks: Sequence[int]) -> np.ndarray:
        import numpy as np

        return np.array([j.from_ticks(t) for j, t in zip(self.joints, ticks, strict=True)])

    def within_limits(self, joints_deg: Sequence[float], tol_deg: float = 1e-9) -> bool:
        """Four finite D-H angles, each inside its joint's limits (plus tol_deg)."""
        q = [float(v) for v in joints_deg]
        return len(q) == len(self.joints) and all(
            math.isfinite(v) and j.limits_deg[0] - tol_deg <= v <= j.limits_deg[1] + tol_deg
            for v, j in zip(q, self.joints, strict=True)
        )
