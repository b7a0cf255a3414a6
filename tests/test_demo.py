"""`palmpick demo --headless --json`: the paper's operational test (Table 4) on the simulated tree."""

from __future__ import annotations

import json

import pytest

from tests.conftest import run_cli

KEYS = {"fruits", "picked", "in_basket", "limit_violations", "sim_seconds", "wall_seconds", "per_fruit"}
FRUIT_KEYS = {"targeting_s", "double_tap_ms", "response_ms", "picked"}


@pytest.fixture(scope="module")
def demo12():
    # the exact-aim operator: this tests the report and the loop, not the operator model (test_operator_human*)
    out = run_cli(
        "demo", "--headless", "--operator", "oracle", "--fruits", "12", "--seed", "7", "--json", timeout=600
    )
    assert out.returncode == 0, out.stderr
    lines = [json.loads(line) for line in out.stdout.splitlines()]
    return lines


def test_report_contract_and_the_issue_target(demo12):
    first, report = demo12[0], demo12[-1]
    assert first["type"] == "start" and first["robot"] == "sim (MuJoCo)" and first["hand"] == "synthetic"
    assert first["operator"] == report["operator"] == "oracle"
    assert KEYS <= set(report)
    assert report["fruits"] == 12 and len(report["per_fruit"]) == 12
    assert report["in_basket"] >= 11
    assert report["picked"] >= 11
    assert report["limit_violations"] == 0
    assert report["sim_seconds"] > 0 and report["wall_seconds"] > 0
    for f in report["per_fruit"]:
        assert FRUIT_KEYS <= set(f)
        if f["picked"]:
            # Table 4's columns: targeting (s), the double tap (ms, the paper's average is 332 ms) and the
            # manipulator's response (ms: here the Protocol 1.0 bus cycle at 1 Mbps, 0.92 ms)
            assert 0.5 < f["targeting_s"] < 30
            assert 150 < f["double_tap_ms"] < 800
            assert f["response_ms"] == pytest.approx(0.92, abs=0.01)
        else:
            assert f["targeting_s"] is None and f["double_tap_ms"] is None and f["response_ms"] is None


def test_every_pick_event_is_reported(demo12):
    picks = [line for line in demo12 if line.get("type") == "pick"]
    assert len(picks) >= 11
    assert all(p["result"] == "done" for p in picks)


def test_same_seed_same_tree_and_operator(config):
    from palmpick.mission.harvest import Mission

    a, b = Mission(config, 4, 3, operator="oracle"), Mission(config, 4, 3, operator="oracle")
    assert a.scene.fruits == b.scene.fruits
    fa = list(a.op.reach((30.0, 220.0, 10.0)))
    fb = list(b.op.reach((30.0, 220.0, 10.0)))
    assert [f.hands[0].palm_position for f in fa] == [f.hands[0].palm_position for f in fb]


@pytest.mark.parametrize(
    "args,message,status",
    [
        (["--fruits", "99"], "argument --fruits: must be a whole number in [0, 40]", 2),  # a usage error
        (["--robot", "serial:/dev/nonexistent-palmpick"], "--hand synthetic needs the simulated tree", 1),
        (
            ["--robot", "usb"],
            "unknown robot 'usb' (known: sim, serial:PORT[@BAUD], dynamixel:PORT[@BAUD])",
            1,
        ),
        (["--robot", "serial:/dev/ttyUSB0@12"], "baud 12 is not one of", 1),
        (["--hand", "glove"], "unknown --hand", 1),
    ],
)
def test_bad_arguments_are_clear_errors(args, message, status, capsys):
    from palmpick.cli import main

    assert main(["demo", "--headless", "--json", *args]) == status
    assert message in capsys.readouterr().err
