"""Interaction box -> sector ring (eqs. 27-28): corners, centre, outside the box, the device box, reachability."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from palmpick.arm.selection import solve
from palmpick.errors import ConfigError
from palmpick.hand.frame import InteractionBox
from palmpick.mapping import Mapper, MappingConfig

try:
    from tests.conftest import run_cli
except ImportError:  # pragma: no cover
    from conftest import run_cli

W, H, D = 235.247, 235.247, 147.751  # the device's interactionBox size: x, y, z


def test_centre_maps_to_the_middle_of_the_sector_ring():
    m = Mapper().map((0.0, 200.0, 0.0))
    assert m.theta_deg == pytest.approx(90.0)
    assert m.r_m == pytest.approx(0.34)
    assert m.z_m == pytest.approx(0.09)
    np.testing.assert_allclose(m.target_m, (0.0, 0.34, 0.09), atol=1e-12)
    assert m.clamped == (False, False, False) and m.outside_mm == 0.0


@pytest.mark.parametrize("sx, sy, sz", list(itertools.product((-1, 1), repeat=3)))
def test_every_corner(sx, sy, sz):
    palm = (sx * W / 2, 200.0 + sy * H / 2, sz * D / 2)
    m = Mapper().map(palm)
    # 2.8.1: box left -> 150 deg, right -> 30 deg; far side (-z, away from the operator) -> r 0.44 m,
    # operator side -> 0.24 m; bottom -> z -0.09 m, top -> 0.27 m
    assert m.theta_deg == pytest.approx(150.0 if sx < 0 else 30.0)
    assert m.r_m == pytest.approx(0.44 if sz < 0 else 0.24)
    assert m.z_m == pytest.approx(-0.09 if sy < 0 else 0.27)
    th = math.radians(m.theta_deg)
    np.testing.assert_allclose(m.target_m, (m.r_m * math.cos(th), m.r_m * math.sin(th), m.z_m), atol=1e-12)
    assert m.clamped == (False, False, False)


def test_left_of_the_box_is_the_operators_left():
    # frame {0}: x0 to the operator's right; a palm at the box's left must put the target at x0 < 0
    assert Mapper().map((-100.0, 200.0, 0.0)).target_m[0] < 0
    assert Mapper().map((100.0, 200.0, 0.0)).target_m[0] > 0


def test_outside_is_clamped_to_the_face_and_flagged_never_extrapolated():
    mp = Mapper()
    far = mp.map((400.0, 200.0, -300.0))
    face = mp.map((W / 2, 200.0, -D / 2))
    assert far.clamped == (True, False, True)
    assert (far.theta_deg, far.r_m, far.z_m) == pytest.approx((face.theta_deg, face.r_m, face.z_m))
    assert far.outside_mm == pytest.approx(math.hypot(400 - W / 2, 300 - D / 2))
    near = mp.map((0.0, 200.0 + H / 2 + 10.0, 0.0))
    assert near.clamped == (False, True, False) and near.z_m == pytest.approx(0.27)
    assert near.outside_mm == pytest.approx(10.0)


def test_the_devices_box_wins_and_eq28_is_used_in_normalised_form():
    # A box centred at z = 50: the printed eq. 28 (z_end + z_l) would put its far face at r != 0.44 m.
    box = InteractionBox(center=(10.0, 250.0, 50.0), size=(200.0, 100.0, 100.0))
    mp = Mapper()
    far = mp.map((10.0, 250.0, 0.0), box)  # z = 0 is this box's far face
    assert far.r_m == pytest.approx(0.44) and far.clamped == (False, False, False)
    near = mp.map((10.0, 250.0, 100.0), box)
    assert near.r_m == pytest.approx(0.24)
    printed_r = 0.2 + 0.24 - (box.center[2] + box.size[2] / 2 + 0.0) / box.size[2] * 0.2
    assert printed_r != pytest.approx(0.44)
    # with use_device_box off, the config's box is used
    cfg_only = Mapper(MappingConfig(use_device_box=False))
    assert cfg_only.map((10.0, 250.0, 0.0), box).r_m == pytest.approx(0.34)


@settings(max_examples=200, deadline=None)
@given(st.floats(-1000, 1000), st.floats(-1000, 1000), st.floats(-1000, 1000))
def test_any_palm_lands_inside_the_working_region(x, y, z):
    m = Mapper().map((x, y, z))
    assert 30.0 - 1e-9 <= m.theta_deg <= 150.0 + 1e-9
    assert 0.24 - 1e-12 <= m.r_m <= 0.44 + 1e-12
    assert -0.09 - 1e-12 <= m.z_m <= 0.27 + 1e-12
    assert math.hypot(*m.target_m[:2]) == pytest.approx(m.r_m)


def test_bad_palm_is_refused():
    with pytest.raises(ValueError):
        Mapper().map((float("nan"), 200.0, 0.0))
    with pytest.raises(ValueError):
        Mapper().map((0.0, 200.0))


def test_the_unreachable_sliver_is_reported_not_forced(arm):
    # r = 0.24 m (operator side), z ~ 0.05 m: no level-gripper solution with theta3 >= -150 deg
    y = 200.0 - H / 2 + (0.05 + 0.09) / 0.36 * H
    m = Mapper().map((0.0, y, D / 2))
    assert m.r_m == pytest.approx(0.24) and m.z_m == pytest.approx(0.05)
    ik = solve(arm, m.target_m)
    # the kinematics names a theta3 beyond the designed 150 deg "interference" (the four-step choice's step 1)
    assert ik.joints_deg is None and ik.reason in ("interference", "theta3_range")
    assert ik.candidates  # the branches were solved and each refused, not skipped
    assert all(c.joints_deg[2] < -150.0 or c.joints_deg[2] > 0 for c in ik.candidates)
    # a point at the centre is fine
    assert solve(arm, Mapper().map((0.0, 200.0, 0.0)).target_m).joints_deg is not None


@pytest.mark.parametrize(
    "raw, field",
    [
        ({"box_size_mm": [235, 0, 147]}, "mapping.box_size_mm[1]"),
        ({"box_center_mm": [0, 200]}, "mapping.box_center_mm"),
        ({"r_far_m": 0.2}, "mapping.r_far_m"),
        ({"z_top_m": -0.1}, "mapping.z_top_m"),
        ({"theta_start_deg": 200}, "mapping.theta_start_deg"),
        ({"theta_end_deg": 150}, "mapping.theta_end_deg"),
        ({"use_device_box": "yes"}, "mapping.use_device_box"),
        ({"box": 1}, "mapping"),
    ],
)
def test_mapping_config_errors_name_the_field(raw, field):
    with pytest.raises(ConfigError) as exc:
        MappingConfig.from_dict(raw)
    assert exc.value.field == field


def test_the_hold_margin_lives_in_safety_only_and_the_old_mapping_key_says_where_it_went(config, tmp_path):
    from importlib import resources

    from palmpick.config import load_config

    assert "clamp_margin_mm" not in config.raw["mapping"]
    assert not hasattr(MappingConfig(), "clamp_margin_mm")
    text = resources.files("palmpick.configs").joinpath("paper.toml").read_text()
    old = tmp_path / "old.toml"
    old.write_text(text.replace("z_top_m = 0.27\n", "z_top_m = 0.27\nclamp_margin_mm = 80.0\n"))
    with pytest.raises(ConfigError) as exc:
        load_config(old)
    assert exc.value.field == "mapping.clamp_margin_mm"
    assert "[safety] hand_margin_mm" in str(exc.value)


def test_paper_toml_has_the_mapping(config):
    assert config.mapping == MappingConfig()


def test_cli_map_json():
    r = run_cli("map", str(-W / 2), str(200 + H / 2), str(-D / 2), "--json")  # the installed entry point
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert {"theta_deg", "r_m", "z_m", "target_m", "clamped"} <= set(out)
    assert out["theta_deg"] == pytest.approx(150.0)
    assert out["r_m"] == pytest.approx(0.44) and out["z_m"] == pytest.approx(0.27)
    assert out["clamped"] == [False, False, False]


def cli(capsys, *args: str) -> tuple[int, str, str]:
    """The CLI in this process (its imports are already loaded): exit code, stdout, stderr."""
    from palmpick.cli import main

    code = main(list(args))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_cli_map_clamps(capsys):
    code, out, _ = cli(capsys, "map", "0", "500", "0", "--json")
    obj = json.loads(out)
    assert code == 0 and obj["clamped"] == [False, True, False] and obj["z_m"] == pytest.approx(0.27)


def test_cli_map_unreachable(capsys):
    y = 200.0 - H / 2 + (0.05 + 0.09) / 0.36 * H
    code, out, _ = cli(capsys, "map", "0", str(y), str(D / 2), "--json")
    obj = json.loads(out)
    assert code == 0 and obj["joints_deg"] is None and obj["reachable"] is False
    assert obj["reason"] in ("interference", "theta3_range")


def test_cli_map_refuses_non_finite_input(capsys):
    code, out, err = cli(capsys, "map", "nan", "200", "0", "--json")
    assert code != 0 and "finite" in err and out == ""
