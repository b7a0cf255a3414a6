"""The options several commands share are declared once (commands/_common.py): each command's --robot and
--hand help lists exactly the kinds that command accepts, and --hand is read by one parser (hand/spec.py)."""

from __future__ import annotations

import pytest

from palmpick.cli import build_parser
from palmpick.errors import PalmpickError
from palmpick.hand.spec import LEAP_URL, HandSpec, parse_hand_spec
from palmpick.robots.spec import ROBOT_KINDS

ACCEPTS = {  # what each command opens (robots/spec.open_robot; serve's `none`: hmi/live.py)
    "demo": {"sim", "serial", "dynamixel"},
    "serve": {"sim", "serial", "dynamixel", "none"},
    "robot-station": {"sim", "serial", "dynamixel"},
}


def _help(command: str, option: str) -> str:
    parser = build_parser(command)
    sub = next(a for a in parser._actions if a.dest == "command").choices[command]
    return " ".join(next(a for a in sub._actions if option in a.option_strings).help.split())


@pytest.mark.parametrize("command", sorted(ACCEPTS))
def test_robot_help_lists_exactly_the_kinds_the_command_takes(command):
    text = _help(command, "--robot")
    listed = {k for k, (form, _) in ROBOT_KINDS.items() if form + " (" in text}
    assert listed == ACCEPTS[command], text


@pytest.mark.parametrize(
    "command,kinds",
    [
        ("demo", ["synthetic", "leap", "replay"]),
        ("serve", ["dragged", "leap", "replay"]),
        ("operator", ["replay", "leap"]),
    ],
)
def test_hand_help_lists_the_kinds_the_command_takes(command, kinds):
    text = _help(command, "--hand")
    forms = {
        "synthetic": "synthetic (",
        "dragged": "dragged (",
        "leap": "leap[:URL] (",
        "replay": "replay:FILE (",
    }
    assert {k for k, f in forms.items() if f in text} == set(kinds), text


def test_one_parser_of_hand_specs():
    assert parse_hand_spec("leap") == HandSpec("leap", LEAP_URL)
    assert parse_hand_spec("leap:ws://10.0.0.2:6437") == HandSpec("leap", "ws://10.0.0.2:6437")
    assert parse_hand_spec("replay:a.json") == HandSpec("replay", "a.json")
    assert parse_hand_spec("dragged", ("dragged", "leap")) == HandSpec("dragged")
    with pytest.raises(PalmpickError, match=r"unknown --hand 'glove' \(known: replay:FILE, leap\[:URL\]\)"):
        parse_hand_spec("glove", ("replay", "leap"))
    with pytest.raises(PalmpickError, match="--hand dragged is not taken here"):
        parse_hand_spec("dragged", ("replay", "leap"))
    with pytest.raises(PalmpickError, match="unknown --hand 'replay:'"):
        parse_hand_spec("replay:")
