"""Shared set-up for the lower-computer tests: a robot config with a quick pick, and the emulator."""

from __future__ import annotations

import copy

import pytest

from palmpick.config import RobotConfig, load_config


def quick_config(**pick_overrides) -> RobotConfig:
    """The paper's arm with a pick that takes well under a second (same phases, shorter times)."""
    base = load_config()
    raw = copy.deepcopy(base.raw)
    raw["pick"].update(
        {
            "close_ms": 60,
            "cut_ms": 120,
            "twist_ms": 60,
            "release_ms": 60,
            "knife_max_on_ms": 300,
            "carry_speed_deg_s": 300.0,
            "carry_via_deg": [],
        }
    )
    raw["pick"].update(pick_overrides)
    return RobotConfig.from_dict(raw, "tests/quick")


@pytest.fixture
def quick_cfg() -> RobotConfig:
    return quick_config()


@pytest.fixture
def emulator(tmp_path, quick_cfg):
    from palmpick.robots.lower.emulator import start_emulator

    emu = start_emulator(quick_cfg, exec_log=str(tmp_path / "exec.log"), link=str(tmp_path / "ttyPP"))
    emu.exec_log = tmp_path / "exec.log"
    emu.link_path = str(tmp_path / "ttyPP")
    yield emu
    emu.stop()


def executed(emu) -> list[str]:
    return [ln for ln in emu.exec_log.read_text().splitlines() if ln]


def first(fetch, pred, timeout: float = 30.0, period: float = 0.0):
    """The first value fetch() returns that satisfies pred, polled until timeout s (a guard against a hang,
    not a bound the test asserts); None when none did."""
    from tests._wait import until

    def probe():
        v = fetch()
        return (v,) if pred(v) else None

    got = until(probe, timeout=timeout, period=period)
    return got[0] if got else None
