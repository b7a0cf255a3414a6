"""The robot config's [board] pins: defaults, the strict key check, the refusals against the board's pin
table (variants/OpenCM904/variant.cpp), and the header the image build compiles them into."""

from __future__ import annotations

import copy
import subprocess
import sys
import tomllib

import pytest

from palmpick.board_config import OPENCM904_PINS, BoardConfig, parse_variant_pins
from palmpick.config import RobotConfig, load_config
from palmpick.errors import ConfigError
from tests._firmware_image import IMAGE_SRC, REPO, VARIANT

PAPER = REPO / "src" / "palmpick" / "configs" / "paper.toml"


def _with_board(**board) -> dict:
    raw = copy.deepcopy(load_config().raw)
    raw["board"] = {**raw.get("board", {}), **board}
    return raw


def test_the_paper_config_keeps_todays_wiring():
    cfg = load_config()
    assert cfg.board == BoardConfig(knife_pin=6, twist_pin=7, gripper_pin=8, dxl_dir_pin=22)
    assert BoardConfig.from_dict(None) == cfg.board  # a config without [board] gets the same pins


def test_an_unknown_key_names_file_section_key_and_the_closest_known_key(tmp_path):
    text = PAPER.read_text().replace("knife_pin =", "knife_pn =", 1)
    assert text != PAPER.read_text()
    path = tmp_path / "my_robot.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as exc:
        load_config(path)
    msg = str(exc.value)
    assert exc.value.field == "board"  # the section; the key is named in the message
    assert "my_robot.toml" in msg and "board" in msg and "'knife_pn'" in msg
    assert "did you mean knife_pin?" in msg


def test_a_pwm_servo_on_a_pin_without_a_timer_channel_is_refused_with_the_pin_named():
    # pin 22 (PC14) is NO_PWM in variant.cpp: the Servo library could not drive it
    with pytest.raises(ConfigError) as exc:
        RobotConfig.from_dict(_with_board(twist_pin=22, dxl_dir_pin=23), "r.toml")
    assert exc.value.field == "board.twist_pin"
    assert "pin 22 (PC14) has no timer channel" in str(exc.value)
    with pytest.raises(ConfigError, match="board.gripper_pin: .*pin 15 \\(PA15\\) has no timer channel"):
        BoardConfig.from_dict({"gripper_pin": 15})


def test_two_functions_on_one_pin_are_refused_with_the_pin_named():
    with pytest.raises(ConfigError) as exc:
        BoardConfig.from_dict({"knife_pin": 8}, "board", "r.toml")
    assert exc.value.field == "board.gripper_pin"
    assert "pin 8 is already board.knife_pin" in str(exc.value)
    with pytest.raises(ConfigError, match="pin 7 is already board.twist_pin"):
        BoardConfig.from_dict({"dxl_dir_pin": 7})


@pytest.mark.parametrize(
    ("board", "field", "words"),
    [
        ({"knife_pin": 30}, "board.knife_pin", "pin 30 is not an OpenCM 9.04 pin (0..29)"),
        ({"knife_pin": -1}, "board.knife_pin", "pin -1 is not an OpenCM 9.04 pin"),
        ({"dxl_dir_pin": 24}, "board.dxl_dir_pin", "pin 24 is Serial3 TX (the 485 EXP bus)"),
        ({"knife_pin": "6"}, "board.knife_pin", "must be a pin number, got '6'"),
        ({"knife_pin": True}, "board.knife_pin", "must be a pin number, got True"),
    ],
)
def test_other_bad_pins_are_refused(board, field, words):
    with pytest.raises(ConfigError) as exc:
        BoardConfig.from_dict(board)
    assert exc.value.field == field
    assert words in str(exc.value)


def test_a_valid_rewiring_is_accepted_and_changes_the_config_id():
    moved = RobotConfig.from_dict(_with_board(twist_pin=9, gripper_pin=10, knife_pin=18), "r.toml")
    assert (moved.board.twist_pin, moved.board.gripper_pin, moved.board.knife_pin) == (9, 10, 18)
    assert moved.hash != load_config().hash  # the cfg id the host sends covers the pins


def test_palmpick_pin_table_is_the_board_packages():
    table = parse_variant_pins((VARIANT / "variant.cpp").read_text(), (VARIANT / "variant.h").read_text())
    assert table == OPENCM904_PINS
    assert len(table) == 30  # PINS_COUNT
    assert sorted(p for p, (_, t) in table.items() if t) == list(range(2, 15))


def _generate(tmp_path, text: str):
    cfg = tmp_path / "robot.toml"
    cfg.write_text(text)
    out = tmp_path / "palmpick_board.h"
    gen = [
        sys.executable,
        str(IMAGE_SRC / "gen_board_header.py"),
        str(cfg),
        str(out),
        "--variant",
        str(VARIANT / "variant.cpp"),
    ]
    return subprocess.run(gen, capture_output=True, text=True), out


def test_the_header_carries_the_configs_pins(tmp_path):
    raw = tomllib.loads(PAPER.read_text())
    text = PAPER.read_text().replace("twist_pin = 7 ", "twist_pin = 9 ")
    assert tomllib.loads(text)["board"]["twist_pin"] == 9 != raw["board"]["twist_pin"]
    result, out = _generate(tmp_path, text)
    assert result.returncode == 0, result.stderr
    header = out.read_text()
    for line in (
        "constexpr int kKnifePin = 6;",
        "constexpr int kTwistPin = 9;",
        "constexpr int kGripperPin = 8;",
        "constexpr int kDxlDirPin = 22;",
    ):
        assert line in header


def test_the_image_build_refuses_a_bad_wiring_before_compiling(tmp_path):
    text = PAPER.read_text().replace("gripper_pin = 8 ", "gripper_pin = 7 ")
    result, out = _generate(tmp_path, text)
    assert result.returncode == 1
    assert "board.gripper_pin" in result.stderr and "pin 7 is already board.twist_pin" in result.stderr
    assert not out.exists()  # nothing written: the build stops here


def test_a_host_with_another_wiring_is_refused_by_the_board(tmp_path):
    # The emulator is the twin of an image built from the paper's [board] (--pins 6070822, what the image's
    # palmpick_board.h compiles in); a host whose config moved the gripper must not drive it.
    from palmpick.robots.lower import LowerRobot
    from palmpick.robots.lower.emulator import start_emulator
    from palmpick.robots.lower.robot import ConfigMismatch

    paper = load_config()
    assert paper.board.wiring == 6070822
    emu = start_emulator(paper, link=str(tmp_path / "ttyPP"))
    try:
        moved = RobotConfig.from_dict(_with_board(gripper_pin=9), "rewired.toml")
        assert moved.board.wiring == 6070922
        r = LowerRobot(emu.port, moved)
        r.link.open()
        with pytest.raises(
            ConfigMismatch, match=r"refused pins=6070922: .*another \[board\] wiring than rewired.toml"
        ):
            r.connect()
        r.close()
        # the same board takes the host whose config is the one its image was built from
        ok = LowerRobot(emu.port, paper)
        ok.link.open()
        ok.connect()
        assert ok.params["pins"] == 6070822
        paper_version_hash = ok.firmware["hash"]
        ok.close()
    finally:
        emu.stop()
    # the twin of an image built from the rewired config takes that config, and its version line's hash
    # (the parameter table as booted, `pins` included) tells the two images apart before any parameter
    emu = start_emulator(moved, link=str(tmp_path / "ttyPP2"))
    try:
        r = LowerRobot(emu.port, moved)
        r.link.open()
        r.connect()
        assert r.firmware["hash"] != paper_version_hash
        r.close()
    finally:
        emu.stop()


def test_the_board_header_and_the_pins_parameter_agree():
    header = load_config().board.header("paper.toml")
    assert "constexpr unsigned long kWiring = 6070822UL;" in header
    # the firmware's default for `pins` is the paper's wiring (firmware/core/params.cpp)
    params_cpp = (REPO / "firmware" / "core" / "params.cpp").read_text()
    assert '{"pins", 0, 99999999, 6070822}' in params_cpp
