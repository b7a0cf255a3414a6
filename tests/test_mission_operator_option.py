"""`palmpick demo --operator human|oracle`: human is the default; the option belongs to the synthetic hand."""

from __future__ import annotations

import json

import pytest

from tests.conftest import need_extra, run_cli


def test_the_demo_says_which_operator_and_reports_cycles():
    """The default is the human-like operator (test_demo runs --operator oracle)."""
    need_extra("mujoco")
    name = "human"
    out = run_cli("demo", "--headless", "--fruits", "1", "--seed", "4", "--json", timeout=300)
    assert out.returncode == 0, out.stderr
    lines = [json.loads(line) for line in out.stdout.splitlines()]
    start, report = lines[0], lines[-1]
    assert start["type"] == "start" and start["operator"] == name and report["operator"] == name
    (fruit,) = report["per_fruit"]
    assert fruit["picked"] and fruit["cycle_s"] > fruit["targeting_s"] > 0
    assert report["picks_empty"] == 0 and report["wrong_fruit"] == 0


def test_operator_with_another_hand_is_a_clear_error(capsys):
    from palmpick.cli import main

    assert main(["demo", "--headless", "--operator", "oracle", "--hand", "leap"]) == 1
    assert "--operator is the synthetic operator's" in capsys.readouterr().err


def test_unknown_operator_is_a_usage_error(capsys):
    from palmpick.cli import main

    assert main(["demo", "--headless", "--operator", "robot"]) == 2
    assert "invalid choice: 'robot'" in capsys.readouterr().err


def test_mission_refuses_an_unknown_operator(config):
    need_extra("mujoco")
    from palmpick.mission.harvest import Mission

    with pytest.raises(ValueError, match="unknown operator 'robot'"):
        Mission(config, 1, 1, operator="robot")
