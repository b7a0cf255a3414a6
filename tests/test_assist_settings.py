"""The assist's mode and level: from the robot config's [assist], changed by the operator's settings, each
change published on "assist"; a bad value is refused with its reason and changes nothing."""

from __future__ import annotations

import math

import pytest

from palmpick.assist.config import AssistConfig
from palmpick.config import RobotConfig, load_config
from palmpick.control.payloads import AssistState
from palmpick.errors import ConfigError
from tests.test_control_loop import Rig


def test_the_config_section_gives_the_start_and_refuses_what_is_not_a_mode_or_level():
    raw = dict(load_config().raw)
    cfg = RobotConfig.from_dict({**raw, "assist": {"mode": "snap", "level": 0.8}})
    assert cfg.assist == AssistConfig("snap", 0.8)
    assert load_config().assist == AssistConfig("off", 0.5)  # the paper's behaviour unless asked
    for bad, why in [
        ({"mode": "magnet"}, "assist.mode: must be one of"),
        ({"level": 1.2}, "assist.level"),
        ({"level": math.nan}, "assist.level"),
        ({"speed": 2}, "speed"),
    ]:
        with pytest.raises(ConfigError, match=why):
            RobotConfig.from_dict({**raw, "assist": bad})


def test_the_operators_setting_changes_mode_and_level_and_says_so(config):
    rig = Rig(config)
    rig.loop.set_setting("assist", "auto")
    rig.loop.set_setting("assist_level", 0.3)
    assert (rig.loop.assist_mode, rig.loop.assist_level) == ("auto", 0.3)
    assert rig.loop.latest["assist"] == AssistState("auto", 0.3, "idle")
    published = [p for topic, _, p in rig.events if topic == "assist"]
    assert published[-2:] == [
        {"mode": "auto", "level": 0.5, "phase": "idle", "fruit": None, "fruit_m": None, "confidence": 0.0},
        {"mode": "auto", "level": 0.3, "phase": "idle", "fruit": None, "fruit_m": None, "confidence": 0.0},
    ]
    n = len(rig.events)
    for key, bad in [
        ("assist", "magnet"),
        ("assist", None),
        ("assist_level", 1.5),
        ("assist_level", math.nan),
    ]:
        with pytest.raises(ValueError, match=key):
            rig.loop.set_setting(key, bad)
    assert (rig.loop.assist_mode, rig.loop.assist_level) == ("auto", 0.3) and len(rig.events) == n
