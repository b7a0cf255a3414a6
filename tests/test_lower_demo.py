"""`palmpick demo --robot serial:PORT` against the firmware emulator: the whole loop over the real line
protocol, on a real Leap recording."""

from __future__ import annotations

import json

from palmpick.link.codec import check_crc
from palmpick.robots.lower import open_lower
from palmpick.robots.lower.emulator import start_emulator
from tests.conftest import run_cli
from tests.hand_fixtures import data_file
from tests.lower_fixtures import operator_reset, quick_config


def test_demo_drives_the_emulated_board(tmp_path, record_property):
    cfg = quick_config()
    log = tmp_path / "exec.log"
    recording = data_file("leapjs-playback/raw/wave.json.lz")
    with start_emulator(cfg, exec_log=str(log)) as emu:
        # the board boots stopped: the demo, which has no operator of its own for a replayed hand, refuses
        # to start and sends the board no motion line
        refused = run_cli("demo", "--robot", f"serial:{emu.port}", "--hand", f"replay:{recording}",
                          "--headless", "--json", timeout=60)  # fmt: skip
        assert refused.returncode == 1 and "stop is latched" in refused.stderr, refused.stderr
        assert [ln[0] for ln in log.read_text().splitlines() if ln] == ["p"] * 6
        # the test is the operator: one deliberate Reset (a 'u' line) before the demo runs
        lower = open_lower(emu.port, cfg)
        lower.connect()
        operator_reset(lower)
        lower.close()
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
    # refused run: 6 'p'; the operator's connect and Reset: 6 'p' and one 'u'; the demo: 6 'p', then motion
    assert [ln[0] for ln in executed[:19]] == ["p"] * 12 + ["u"] + ["p"] * 6 and len(controls) > 50
    assert [ln[0] for ln in executed].count("u") == 1  # the demo itself never resets the stop
    # every goal the board wrote is inside the servos' limits from the config
    limits = [sorted((j.to_ticks(j.limits_deg[0]), j.to_ticks(j.limits_deg[1]))) for j in cfg.arm.joints]
    for (lo, hi), (_id, _pos, goal, _torque) in zip(limits, stats["servos"], strict=True):
        assert lo <= goal <= hi
    assert stats["bad_lines"] == 0 and stats["knife_switch_ons"] == 0
    # every 'c' the board executed, parsed: a valid line, targets inside the config's joint limits (servo
    # angles, arm/model.py's calibration), a speed of at least 1 and at most the configured moving speed
    # and the slowest servo's top speed
    top = min(cfg.safety.moving_speed_deg_s, float(min(cfg.arm.max_speed_deg_s)))
    servo_limits = [sorted(j.to_servo_deg(x) for x in j.limits_deg) for j in cfg.arm.joints]
    speeds, moved = [], 0
    previous = None
    for ln in controls:
        body = check_crc(ln.encode())  # the log holds the line as it arrived, CRC and all
        toks = body.split(" ")
        assert len(toks) == 7 and toks[0] == "c", ln
        targets, v = [int(t) / 100 for t in toks[2:6]], int(toks[6])
        for (lo, hi), t in zip(servo_limits, targets, strict=True):
            assert lo - 0.005 <= t <= hi + 0.005, (ln, lo, hi)
        assert 1 <= v <= round(top * 100), (ln, top)
        speeds.append(v)
        moved += (
            previous is not None and max(abs(a - b) for a, b in zip(targets, previous, strict=True)) > 0.01
        )
        previous = targets
    record_property("controls_executed", len(controls))
    record_property("controls_that_moved", moved)
    record_property("fastest_cdeg_s", max(speeds))
    assert moved > 50, f"only {moved} of {len(controls)} executed commands moved the arm"
