"""The control loop (control/loop.py) on LowerRobot and the firmware emulator: a double tap at the ready pose
makes the board run its own pick sequence ('d') and the loop sees it through to the end.

The frames carry the time of a clock the test advances one sensor period (1/FPS) per frame, and the loop runs
on the same clock: the double tap is a property of those timestamps, so a stalled host (a loaded machine
delivering a frame late) cannot stretch it out of the detector's window. The clock is never let run ahead of
the wall, so the emulated board, which moves in real time, is never asked to follow a faster hand than a real
Leap's. Every wait is for an event (the arm at ready, the pick's record, the board's pick done); the bounds
on them are in frames of that clock and only stop a hung run."""

from __future__ import annotations

import time

import numpy as np

from palmpick.control.clock import SimClock
from palmpick.control.loop import ControlLoop
from palmpick.robots.lower import LowerRobot
from palmpick.robots.lower.emulator import start_emulator
from tests.control_frames import FPS, double_tap_dip, frame
from tests.lower_fixtures import quick_config

CENTRE = np.array([0.0, 200.0, 0.0])  # the interaction box's centre: the hand over the ready pose
T0_US = 1_000_000_000  # the first frame's Leap timestamp
STALL_S = 0.3  # a host stall between the two taps, longer than their gap: wall-clock timestamps lost the tap


def test_a_double_tap_runs_the_pick_on_the_board(tmp_path):
    cfg = quick_config()
    log = tmp_path / "exec.log"
    clock = SimClock()
    with start_emulator(cfg, exec_log=str(log)) as emu:
        robot = LowerRobot(emu.port, cfg)
        robot.link.open()
        loop = ControlLoop(cfg, robot, clock, wait=time.sleep)
        loop.start()
        assert loop.modes.mode == "stopped"  # the board booted stopped, and the host with it
        loop.reset(by="the test's operator")  # the operator's explicit Reset, then a mode
        loop.set_mode("ready")
        wall0 = time.monotonic()
        k = 0

        def run_until(event, max_frames: int, dip=lambda t: 0.0, stall_at_s: float | None = None) -> int:
            """Frames one sensor period apart until event() holds; returns how many were sent. stall_at_s: the
            host stalls STALL_S of wall time before the first frame at or after that clock time."""
            nonlocal k
            for n in range(max_frames):
                if event():
                    return n
                k += 1
                clock.advance_to(k / FPS)
                t = clock.now_s()
                if stall_at_s is not None and t >= stall_at_s:
                    time.sleep(STALL_S)
                    stall_at_s = None
                ahead = t - (time.monotonic() - wall0)
                if ahead > 0:  # the clock never outruns the wall (the board moves in real time)
                    time.sleep(ahead)
                loop.on_frame(frame(T0_US + round(t * 1e6), CENTRE, dip(t), fid=k))
            return max_frames

        # ramps from the zero pose to ready at the safety speed: 60 s of frames only stop a hung board
        n = run_until(lambda: loop.tracking, int(60 * FPS))
        assert loop.tracking, f"the arm did not reach ready in {n} frames ({n / FPS:.1f} s of frames)"
        run_until(lambda: False, int(0.5 * FPS))  # the hand rests over ready
        first_low = clock.now_s() + 0.4
        n = run_until(
            lambda: bool(loop.picks),
            int(1.2 * FPS),
            dip=lambda t: double_tap_dip(t, first_low),
            stall_at_s=first_low + 0.11,  # between the first tap's lowest point and the second's
        )
        accepted = [p for p in loop.picks if p.accepted]
        assert accepted, [(p.refusal, p.accepted) for p in loop.picks]
        rec = accepted[0]
        # the trigger came after the second tap's lowest point (first_low + 0.22 s), in the frames' own time
        t_trigger = (rec.trigger_us - T0_US) / 1e6
        assert first_low + 0.22 <= t_trigger + 1e-9 < first_low + 1.2, (t_trigger, first_low, rec)
        # the board's pick runs in real time: frames until its done comes back (120 s of frames: a hang)
        n = run_until(lambda: loop.modes.mode == "ready" and rec.result is not None, int(120 * FPS))
        assert rec.result == "done", f"the pick ended {rec.result!r} after {n} frames"
        assert loop.stats.limit_violations == 0
        stats = emu.stats()
        robot.close()
    executed = [ln for ln in log.read_text().splitlines() if ln]
    picks = [ln for ln in executed if ln.startswith("d ")]
    assert len(picks) == 1 and len(picks[0].split("*")[0].split()) == 6  # 'd SEQ' and the ready pose
    assert stats["knife_switch_ons"] == 1 and stats["gripper_us_at_knife_on"] == cfg.pick.gripper_closed_us
    assert stats["bad_lines"] == 0
