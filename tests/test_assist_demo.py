"""`palmpick demo --assist off|snap|auto`: the mode is the mission's, said at the start and in the report;
the option belongs to the synthetic hand."""

from __future__ import annotations

import json

from tests.conftest import need_extra, run_cli


def test_the_demo_runs_the_assist_it_is_given_and_says_so():
    need_extra("mujoco")
    out = run_cli(
        "demo", "--headless", "--fruits", "1", "--seed", "4", "--assist", "snap", "--json", timeout=300
    )
    assert out.returncode == 0, out.stderr
    lines = [json.loads(line) for line in out.stdout.splitlines()]
    start, report = lines[0], lines[-1]
    assert start["assist"] == report["assist"] == "snap"
    assert report["in_basket"] == 1 and report["wrong_fruit"] == 0 and report["limit_violations"] == 0
    assert report["perception_frames"] > 0  # snap saw the fruit through the cameras


def test_assist_with_another_hand_or_an_unknown_mode_is_a_clear_error(capsys):
    from palmpick.cli import main

    assert main(["demo", "--headless", "--assist", "auto", "--hand", "leap"]) == 1
    assert "--assist is the synthetic mission's" in capsys.readouterr().err
    assert main(["demo", "--headless", "--assist", "magnet"]) == 2
    assert "invalid choice: 'magnet'" in capsys.readouterr().err
