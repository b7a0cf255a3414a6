"""The control loop (control/loop.py) in real time on LowerRobot and the firmware emulator: a double tap at
the ready pose makes the board run its own pick sequence ('d') and the loop sees it through to the end."""

from __future__ import annotations

import time

import numpy as np

from palmpick.control.clock import WallClock
from palmpick.control.loop import ControlLoop
from palmpick.robots.lower import LowerRobot
from palmpick.robots.lower.emulator import start_emulator
from tests.control_frames import FPS, double_tap_dip, frame
from tests.lower_fixtures import quick_config

CENTRE = np.array([0.0, 200.0, 0.0])  # the interaction box's centre: the hand over the ready pose


def test_a_double_tap_runs_the_pick_on_the_board(tmp_path):
    cfg = quick_config()
    log = tmp_path / "exec.log"
    with start_emulator(cfg, exec_log=str(log)) as emu:
        robot = LowerRobot(emu.port, cfg)
        robot.link.open()
        loop = ControlLoop(cfg, robot, WallClock(), wait=time.sleep)
        loop.start()
        assert loop.modes.mode == "stopped"  # the board booted stopped, and the host with it
        loop.reset(by="the test's operator")  # the operator's explicit Reset, then a mode
        loop.set_mode("ready")
        t_start = time.monotonic()
        k = 0

        def run(seconds, dip=lambda t: 0.0, until=lambda: False):
            nonlocal k
            end = time.monotonic() + seconds
            while time.monotonic() < end and not until():
                k += 1
                t = time.monotonic() - t_start
                loop.on_frame(frame(int(1e9 + t * 1e6), CENTRE, dip(t), fid=k))
                time.sleep(max(0.0, 1.0 / FPS - 0.002))

        run(8.0, until=lambda: loop.tracking)  # ramps from the zero pose to ready at the safety speed
        assert loop.tracking
        run(0.5)
        first_low = time.monotonic() - t_start + 0.4
        run(1.2, dip=lambda t: double_tap_dip(t, first_low))
        accepted = [p for p in loop.picks if p.accepted]
        assert accepted, [(p.refusal, p.accepted) for p in loop.picks]
        run(15.0, until=lambda: loop.modes.mode == "ready" and accepted[0].result is not None)
        rec = accepted[0]
        assert rec.result == "done"
        assert loop.stats.limit_violations == 0
        stats = emu.stats()
        robot.close()
    executed = [ln for ln in log.read_text().splitlines() if ln]
    picks = [ln for ln in executed if ln.startswith("d ")]
    assert len(picks) == 1 and len(picks[0].split("*")[0].split()) == 6  # 'd SEQ' and the ready pose
    assert stats["knife_switch_ons"] == 1 and stats["gripper_us_at_knife_on"] == cfg.pick.gripper_closed_us
    assert stats["bad_lines"] == 0
