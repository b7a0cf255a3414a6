"""The firmware's sources against the host's data and the issue's rules: the parameter table and the servo
models agree between C++ and Python, the core has no Arduino.h and no heap, and the board image fits."""

from __future__ import annotations

import json
import re
from pathlib import Path

from palmpick.arm.servos import servo_models
from palmpick.link.params import PARAM_KEYS
from tests.conftest import unavailable

FIRMWARE = Path(__file__).resolve().parents[1] / "firmware"


def _strip_comments(text: str) -> str:
    return re.sub(r"//[^\n]*|/\*.*?\*/", "", text, flags=re.S)


def test_parameter_table_order_matches_the_host():
    src = (FIRMWARE / "core" / "params.cpp").read_text()
    table = src[src.index("kParamDefs[kParamCount] = {") :]
    keys = re.findall(r'\{"([a-z0-9_]+)",', table)
    assert tuple(keys) == PARAM_KEYS  # the hash is over this order: both sides must agree


def test_servo_models_match_the_host_tables():
    src = _strip_comments((FIRMWARE / "core" / "servo_models.cpp").read_text())
    rows = re.findall(r'\{"(MX-28|AX-12A)", (\d+), (\d+), (\d+), (\d+), (\d+), (\d+), (\d+),', src)
    assert {r[0] for r in rows} == {"MX-28", "AX-12A"}
    for name, number, resolution, span_cdeg, centre, unit_mrpm, max_value, no_load in rows:
        m = servo_models()[name]
        assert int(number) == m.model_number
        assert int(resolution) == m.resolution
        assert int(span_cdeg) == round(m.angle_span_deg * 100)
        assert int(centre) == m.centre_tick
        assert int(unit_mrpm) == round(m.speed_unit_rpm * 1000)
        assert int(max_value) == m.max_speed_value
        assert int(no_load) == round(m.max_speed_rpm)


def test_core_has_no_arduino_and_no_heap():
    for path in sorted((FIRMWARE / "core").glob("*.?pp")):
        code = _strip_comments(path.read_text())
        assert "Arduino.h" not in code, path.name
        for pattern in (r"\bmalloc\b", r"\bfree\(", r"\bnew\b", r"std::vector", r"std::string", r"std::map"):
            assert not re.search(pattern, code), f"{path.name}: {pattern}"


def test_board_image_fits_the_opencm904():
    report = FIRMWARE / "build-arm" / "palmpick-opencm904.elf.size.json"
    if not report.is_file():
        unavailable("the ARM cross build has not run here (make firmware-arm; make test runs it first)")
    size = json.loads(report.read_text())
    assert size["flash_max"] == 116_736 and size["ram_max"] == 20_480
    assert 0 < size["flash_bytes"] <= size["flash_max"]
    assert 0 < size["ram_bytes"] <= size["ram_max"]
