"""`--robot` specs: one baud table for the host link, the bus config and the page's Connect list."""

from __future__ import annotations

import pytest

from palmpick.config import PROTOCOL1_BAUDS, BusConfig
from palmpick.errors import PalmpickError
from palmpick.robots.spec import RobotSpec, parse_robot_spec


@pytest.mark.parametrize("baud", PROTOCOL1_BAUDS)
def test_every_protocol1_rate_the_bus_config_takes_is_a_robot_spec_rate(baud: int) -> None:
    # the MX-28 / AX-12A e-manuals' Baud Rate table (address 4) lists 19,200 bps (value 103); a spec
    # refused it while [bus] baud accepted it
    assert BusConfig.from_dict({"baud": baud}).baud == baud
    assert parse_robot_spec(f"dynamixel:/dev/ttyUSB0@{baud}") == RobotSpec("dynamixel", "/dev/ttyUSB0", baud)


@pytest.mark.parametrize(
    "text", ["serial:/dev/ttyUSB0@19201", "dynamixel:/dev/ttyUSB0@0", "serial:/dev/x@fast"]
)
def test_a_rate_off_the_table_is_refused_with_its_name(text: str) -> None:
    with pytest.raises(PalmpickError, match="baud"):
        parse_robot_spec(text)
