"""A recorded demo session (the real loop, the MuJoCo arm, the synthetic operator) reports the same Table 4
figures the demo reports for itself, and replays through `palmpick replay`."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from palmpick.record.mcap_reader import read_session
from palmpick.record.table4 import table4


def cli(*args: str) -> list[str]:
    """Run a palmpick command in this process (as `palmpick ARGS`); its stdout lines."""
    import contextlib
    import io

    from palmpick.cli import main

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(list(args))
    assert rc == 0, f"palmpick {' '.join(args)} exited {rc}"
    return buf.getvalue().splitlines()


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    session = out / "demo.mcap"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "palmpick.cli",
            "demo",
            "--headless",
            "--operator",
            "oracle",  # the report and the replay are tested here, not the operator model
            "--fruits",
            "3",
            "--seed",
            "7",
            "--json",
            "--record",
            str(session),
        ],
        capture_output=True,
        text=True,
        timeout=240,
        check=True,
    )
    report = json.loads(r.stdout.strip().splitlines()[-1])
    return session, report


def test_report_matches_the_demos_own_figures(demo) -> None:
    session, report = demo
    s = read_session(session)
    assert s.complete and s.config_hash is not None
    t = table4(s)
    picked = [f for f in report["per_fruit"] if f["picked"]]
    assert len(picked) == report["picked"] >= 2
    assert t.picks_done == report["picked"] and len([r for r in t.rows if r.picked]) == report["picked"]
    # a sequence that ran to its end with an empty gripper is no picked fruit, in the demo and the table alike
    empty = [f for f in report["per_fruit"] if (f["note"] or "").startswith("pick done, fruit held: False")]
    assert t.picks_empty == len(empty) == len([r for r in t.rows if r.empty])
    # per_fruit is listed by fruit, the table by time: pair them by their double-tap duration
    rows = sorted((r for r in t.rows if r.picked), key=lambda r: r.double_tap_ms)
    figs = sorted(picked, key=lambda f: f["double_tap_ms"])
    for row, fig in zip(rows, figs, strict=True):
        assert row.double_tap_ms == pytest.approx(fig["double_tap_ms"], abs=0.1)
        # targeting from the events' device timestamps vs the loop's clock: equal within one frame
        assert row.targeting_s == pytest.approx(fig["targeting_s"], abs=0.02)
        # the robot's acks (the simulated bus cycle): the same mean as the demo's
        assert row.response_ms == pytest.approx(fig["response_ms"], abs=0.01) and row.acks > 10


def test_report_command_and_replay_of_the_demo_session(demo, tmp_path: Path) -> None:
    session, report = demo
    rep = json.loads(cli("report", str(session), "--json", "--plots", str(tmp_path))[-1])
    assert rep["picks_done"] == report["picked"]
    assert all((tmp_path / n).stat().st_size > 10_000 for n in ("palm.png", "joints.png", "targeting.png"))
    summary = json.loads(cli("replay", str(session), "--json")[-1])
    # the raw frames the operator produced hold every double tap the loop acted on
    assert summary["type"] == "summary" and summary["frames"] > 1000 and summary["picks"] >= report["picked"]
