"""The pick sequence's parameters: one definition for the simulator (Python) and the firmware (the board).

Paper 2.8.2: after the double tap the host sends 'd'; the lower computer closes the gripper, cuts the
stalk, twists the fruit, unloads it into the basket, returns and reports "operation finished". The paper
gives no times or angles; the defaults in configs/paper.toml are palmpick's and are sent to the board on
connect (its reply echoes the config hash).

PWM servos (LDX-335MG, gripper and wrist twist) take 0.5-2.5 ms pulses (paper 2.1); the knife is the
GA12-N20 motor switched by a MOSFET, so it only has an on-time.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from palmpick.errors import ConfigError
from palmpick.fields import choice, integer, is_finite_vector, number, reject_unknown, table

if TYPE_CHECKING:
    from palmpick.arm.model import ArmModel

PWM_MIN_US, PWM_MAX_US = 500, 2500  # paper 2.1: 0.5-2.5 ms pulses
READY_RULES = ("box_centre", "pose")

_KEYS = {
    "gripper_open_us",
    "gripper_closed_us",
    "twist_neutral_us",
    "twist_twisted_us",
    "close_ms",
    "cut_ms",
    "twist_ms",
    "release_ms",
    "knife_max_on_ms",
    "carry_speed_deg_s",
    "arrive_tol_deg",
    "move_timeout_ms",
    "drop_pose_deg",
    "carry_via_deg",
    "ready_rule",
    "ready_pose_deg",
}


def _pulse(raw: Mapping[str, Any], key: str, field: str, default: int) -> int:
    return integer(raw.get(key, default), f"{field}.{key}", lo=PWM_MIN_US, hi=PWM_MAX_US, unit="us")


def _ms(raw: Mapping[str, Any], key: str, field: str, default: int, lo: int = 1, hi: int = 60_000) -> int:
    return integer(raw.get(key, default), f"{field}.{key}", lo=lo, hi=hi, unit="ms")


def _pos(raw: Mapping[str, Any], key: str, field: str, default: float) -> float:
    return number(raw.get(key, default), f"{field}.{key}", lo=0.0, lo_open=True)


def _pose(raw: Mapping[str, Any], key: str, field: str) -> tuple[float, float, float, float] | None:
    v = raw.get(key)
    if v is None:
        return None
    if not is_finite_vector(v, 4):
        raise ConfigError(f"{field}.{key}", f"must be 4 D-H angles in degrees, got {v!r}")
    return (float(v[0]), float(v[1]), float(v[2]), float(v[3]))


def _via(raw: Mapping[str, Any], key: str, field: str, default):
    if key not in raw:
        return default
    v = raw[key]
    if v == []:
        return None  # an empty list: carry straight to the drop pose
    if not is_finite_vector(v, 3):
        raise ConfigError(f"{field}.{key}", f"must be [theta2, theta3, theta4] in degrees or [], got {v!r}")
    return (float(v[0]), float(v[1]), float(v[2]))


@dataclass(frozen=True)
class PickSequence:
    """Times, pulses and poses of the pick (paper 2.8.2). Validated when built; errors name the field."""

    gripper_open_us: int = 1000
    gripper_closed_us: int = 2000
    twist_neutral_us: int = 1500
    twist_twisted_us: int = 2200
    close_ms: int = 400
    cut_ms: int = 600
    twist_ms: int = 400
    release_ms: int = 500
    knife_max_on_ms: int = 1000  # the knife never runs longer than this, whatever cut_ms says
    carry_speed_deg_s: float = 60.0  # capped by the moving speed the host last sent (settings window)
    arrive_tol_deg: float = 1.0  # carrying / returning ends when every joint is this close
    move_timeout_ms: int = 15000  # carrying (or returning) longer than this aborts the pick
    drop_pose_deg: tuple[float, float, float, float] = (10.0, 21.7, -120.0, 98.3)
    # carrying and returning pass through this tucked pose (theta2..4; the waist stays where it is) so the
    # gripper leaves the tree backwards and up instead of sweeping through it
    carry_via_deg: tuple[float, float, float] | None = (134.0, -133.0, -1.0)
    ready_rule: str = "box_centre"  # the ready pose: IK of the mapped interaction-box centre, or "pose"
    ready_pose_deg: tuple[float, float, float, float] | None = None

    @classmethod
    def from_dict(cls, raw: Mapping[str, Any] | None, field: str = "pick") -> PickSequence:
        raw = table(raw, field)
        reject_unknown(raw, _KEYS, field)
        d = cls()
        rule = choice(raw.get("ready_rule", d.ready_rule), f"{field}.ready_rule", READY_RULES)
        ready = _pose(raw, "ready_pose_deg", field)
        if rule == "pose" and ready is None:
            raise ConfigError(f"{field}.ready_pose_deg", 'is required when ready_rule = "pose"')
        seq = cls(
            gripper_open_us=_pulse(raw, "gripper_open_us", field, d.gripper_open_us),
            gripper_closed_us=_pulse(raw, "gripper_closed_us", field, d.gripper_closed_us),
            twist_neutral_us=_pulse(raw, "twist_neutral_us", field, d.twist_neutral_us),
            twist_twisted_us=_pulse(raw, "twist_twisted_us", field, d.twist_twisted_us),
            close_ms=_ms(raw, "close_ms", field, d.close_ms),
            cut_ms=_ms(raw, "cut_ms", field, d.cut_ms),
            twist_ms=_ms(raw, "twist_ms", field, d.twist_ms),
            release_ms=_ms(raw, "release_ms", field, d.release_ms),
            knife_max_on_ms=_ms(raw, "knife_max_on_ms", field, d.knife_max_on_ms, hi=10_000),
            carry_speed_deg_s=_pos(raw, "carry_speed_deg_s", field, d.carry_speed_deg_s),
            arrive_tol_deg=_pos(raw, "arrive_tol_deg", field, d.arrive_tol_deg),
            move_timeout_ms=_ms(raw, "move_timeout_ms", field, d.move_timeout_ms),
            drop_pose_deg=_pose(raw, "drop_pose_deg", field) or d.drop_pose_deg,
            carry_via_deg=_via(raw, "carry_via_deg", field, d.carry_via_deg),
            ready_rule=rule,
            ready_pose_deg=ready,
        )
        if seq.gripper_open_us == seq.gripper_closed_us:
            raise ConfigError(f"{field}.gripper_closed_us", "must differ from gripper_open_us")
        if seq.cut_ms > seq.knife_max_on_ms:
            raise ConfigError(
                f"{field}.cut_ms", f"{seq.cut_ms} ms exceeds knife_max_on_ms {seq.knife_max_on_ms}"
            )
        return seq

    def check_against(self, arm: ArmModel, field: str = "pick") -> None:
        """Poses must lie inside the arm's joint limits (arm: palmpick.arm.model.ArmModel)."""
        poses = {"drop_pose_deg": self.drop_pose_deg, "ready_pose_deg": self.ready_pose_deg}
        if self.carry_via_deg is not None:
            poses["carry_via_deg"] = (self.drop_pose_deg[0], *self.carry_via_deg)
        for key, pose in poses.items():
            if pose is not None and not arm.within_limits(pose):
                raise ConfigError(f"{field}.{key}", f"{list(pose)} is outside the arm's joint limits")
