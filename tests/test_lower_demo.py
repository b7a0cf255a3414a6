"""`palmpick demo --robot serial:PORT` against the firmware emulator: the whole loop over the real line
protocol, on a real Leap recording."""

from __future__ import annotations

import json

from palmpick.robots.lower.emulator import start_emulator
from tests.conftest import run_cli
from tests.hand_fixtures import data_file
from tests.lower_fixtures import quick_config


def test_demo_drives_the_emulated_board(tmp_path):
    cfg = quick_config()
    log = tmp_path / "exec.log"
    recording = data_file("leapjs-playback/raw/wave.json.lz")
    with start_emulator(cfg, exec_log=str(log)) as emu:
        r = run_cli("demo", "--robot", f"serial:{emu.port}", "--hand", f"replay:{recording}", "--headless",
                    "--json", timeout=240)  # fmt: skip
        stats = emu.stats()
    assert r.returncode == 0, r.stderr
    lines = [json.loads(x) for x in r.stdout.splitlines()]
    assert lines[0]["robot"] == f"lower computer on {emu.port}"  # it says which robot it drives
    report = lines[-1]
    assert report["limit_violations"] == 0 and report["in_basket"] is None
    executed = [ln for ln in log.read_text().splitlines() if ln]
    controls = [ln for ln in executed if ln.startswith("c ")]
    assert [ln[0] for ln in executed[:6]] == ["p"] * 6 and len(controls) > 50
    # the board boots stopped: the demo's operator reset it once, said so, before the first motion line
    assert lines[1] == {"type": "reset", "cause": "board stopped at connect", "by": "demo operator"}
    assert executed[6][0] == "u" and [ln[0] for ln in executed].count("u") == 1
    # every goal the board wrote is inside the servos' limits from the config
    limits = [sorted((j.to_ticks(j.limits_deg[0]), j.to_ticks(j.limits_deg[1]))) for j in cfg.arm.joints]
    for (lo, hi), (_id, _pos, goal, _torque) in zip(limits, stats["servos"], strict=True):
        assert lo <= goal <= hi
    assert stats["bad_lines"] == 0 and stats["knife_switch_ons"] == 0
