"""The arm as data: the robot TOML, its validation, and the servo calibration."""

import math
import tomllib
from importlib import resources

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from palmpick.arm.servos import servo_model
from palmpick.config import RobotConfig, load_config
from palmpick.errors import ConfigError


def paper_raw() -> dict:
    return tomllib.loads(resources.files("palmpick.configs").joinpath("paper.toml").read_text())


def test_paper_arm_numbers(arm):
    assert (arm.d1, arm.a1, arm.a2, arm.a3) == (0.053, 0.200, 0.179, 0.140)
    assert [r.alpha_deg for r in arm.dh] == [90.0, 0.0, 0.0, 0.0]
    assert arm.theta3_max_deg == 150.0 and arm.t_pi == 100.0 and arm.snap_theta1 is False
    assert [j.servo.name for j in arm.joints] == ["MX-28", "MX-28", "MX-28", "AX-12A"]
    assert [j.id for j in arm.joints] == [1, 2, 3, 4]


def test_zero_mode_is_arm_straight_up(arm):
    # paper 2.8.2: all servo angles 0 = the arm straight up = D-H (theta1, 90, 0, 0)
    q = arm.zero_pose_deg
    assert q[1:].tolist() == [90.0, 0.0, 0.0]
    assert np.allclose(arm.to_servo_deg(q), 0.0)
    ticks = arm.to_ticks(q)
    assert ticks == [2048, 2048, 2048, 512]  # every servo at its centre tick


def test_servo_models_differ_in_span():
    mx, ax = servo_model("MX-28"), servo_model("AX-12A")
    assert mx.deg_per_tick == pytest.approx(0.08789, abs=1e-5)  # e-manual: 0.088 deg/unit
    assert ax.deg_per_tick == pytest.approx(0.29297, abs=1e-5)  # 300 deg / 1024, not 360 / 1024
    assert mx.max_speed_deg_s == pytest.approx(330.0)  # 55 rpm
    assert mx.speed_to_value(mx.value_to_speed(100)) == 100
    assert ax.value_to_speed(1023) == pytest.approx(1023 * 0.111 * 6)
    assert mx.speed_to_value(0.0) == 1  # 0 would mean "no speed control": the fastest, never sent


@given(st.integers(0, 4095), st.integers(0, 1023))
def test_ticks_round_trip(mx_tick, ax_tick):
    mx, ax = servo_model("MX-28"), servo_model("AX-12A")
    assert mx.deg_to_ticks(mx.ticks_to_deg(mx_tick)) == mx_tick
    assert ax.deg_to_ticks(ax.ticks_to_deg(ax_tick)) == ax_tick


@settings(deadline=None)  # no wall-clock bound: a loaded host took 263 ms for one example
@given(st.lists(st.floats(-1, 1), min_size=4, max_size=4))
def test_dh_to_ticks_round_trip_within_half_a_tick(fracs):
    arm = load_config().arm
    lim = arm.limits_deg
    q = lim[:, 0] + (np.array(fracs) + 1) / 2 * (lim[:, 1] - lim[:, 0])
    back = arm.from_ticks(arm.to_ticks(q))
    half_tick = np.array([j.servo.deg_per_tick / 2 for j in arm.joints])
    assert np.all(np.abs(back - q) <= half_tick + 1e-9)


def test_sign_and_offset_are_calibration_data():
    raw = paper_raw()
    raw["arm"]["joints"][1]["sign"] = -1
    raw["arm"]["joints"][1]["offset_deg"] = 80.0
    raw["arm"]["joints"][1]["limits_deg"] = [0.0, 170.0]
    arm = RobotConfig.from_dict(raw).arm
    assert arm.joints[1].to_servo_deg(100.0) == -20.0
    assert arm.joints[1].from_servo_deg(-20.0) == 100.0


@pytest.mark.parametrize(
    "path, value, field",
    [
        (("arm", "joints", 2, "servo"), "MX-29", "arm.joints[2].servo"),
        (("arm", "joints", 0, "id"), 300, "arm.joints[0].id"),
        (("arm", "joints", 0, "id"), 2, "arm.joints"),  # duplicate id
        (("arm", "joints", 3, "sign"), 0, "arm.joints[3].sign"),
        (("arm", "joints", 1, "limits_deg"), [10, 5], "arm.joints[1].limits_deg"),
        (("arm", "joints", 3, "limits_deg"), [-160, 0], "arm.joints[3].limits_deg"),  # beyond the AX-12A
        (("arm", "dh", 1, "a"), "long", "arm.dh[1].a"),
        (("arm", "dh", 2, "a"), float("nan"), "arm.dh[2].a"),
        (("arm", "theta3_max_deg"), 200.0, "arm.theta3_max_deg"),
        (("arm", "t_pi"), -1.0, "arm.t_pi"),
        (("arm", "snap_theta1"), "yes", "arm.snap_theta1"),
        (("bus", "baud"), 12, "bus.baud"),
        (("bus", "return_delay_us"), 3, "bus.return_delay_us"),
    ],
)
def test_bad_values_are_refused_naming_the_field(path, value, field):
    raw = paper_raw()
    node = raw
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    with pytest.raises(ConfigError) as err:
        RobotConfig.from_dict(raw)
    assert err.value.field == field
    assert str(err.value).startswith(field)


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        load_config(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[arm\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(bad)


def test_a_users_arm_is_another_file(tmp_path):
    text = resources.files("palmpick.configs").joinpath("paper.toml").read_text()
    mine = tmp_path / "mine.toml"
    mine.write_text(
        text.replace("a = 0.179", "a = 0.150").replace('name = "chen2024-paper-arm"', 'name = "mine"')
    )
    cfg = load_config(mine)
    assert cfg.name == "mine" and cfg.arm.a2 == 0.150
    assert cfg.hash != load_config().hash
    assert math.isclose(load_config().arm.a2, 0.179)
