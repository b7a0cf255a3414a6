"""The [hand] config section: validated when built, errors name the field."""

from __future__ import annotations

import pytest

from palmpick.config import RobotConfig, load_config
from palmpick.errors import ConfigError
from palmpick.hand.config import HandConfig


def test_defaults_right_hand_and_leapjs_url():
    cfg = load_config().hand
    assert cfg == HandConfig(steering_side="right", leap_url="ws://127.0.0.1:6437", reconnect_s=1.0)


@pytest.mark.parametrize(
    ("raw", "field"),
    [
        ({"steering_side": "both"}, "hand.steering_side"),
        ({"leap_url": "http://x"}, "hand.leap_url"),
        ({"leap_url": 5}, "hand.leap_url"),
        ({"reconnect_s": 0}, "hand.reconnect_s"),
        ({"reconnect_s": True}, "hand.reconnect_s"),
        ({"colour": "red"}, "hand"),  # an unknown key: the section, the key in the message
    ],
)
def test_bad_values_name_the_field(raw, field):
    base = dict(load_config().raw)
    with pytest.raises(ConfigError) as err:
        RobotConfig.from_dict({**base, "hand": raw})
    assert err.value.field == field


def test_a_left_steering_config_loads():
    base = dict(load_config().raw)
    assert RobotConfig.from_dict({**base, "hand": {"steering_side": "left"}}).hand.steering_side == "left"
