"""The host's latched stop (control/loop.py, control/modes.py) on the MuJoCo arm, and the host-side latch
of the direct Dynamixel backend on the emulated servo bus (real Protocol 1.0 bytes on a pty): after a stop
no mode request releases the loop, only reset(), which leaves it idle and held and moves nothing; a robot
attached (Connect) or lost is stopped with its cause; the latch and the reset are published."""

from __future__ import annotations

import numpy as np
import pytest

from palmpick.control.loop import CAUSE_CONNECTED, CAUSE_ESTOP, CAUSE_REMOTE_ESTOP, ControlLoop
from palmpick.control.modes import ModeMachine, StopLatched
from palmpick.control.payloads import to_json
from palmpick.robots.base import RobotStopped
from palmpick.robots.sim.robot import SimRobot
from palmpick.robots.sim.scene import make_scene
from tests.control_frames import frame
from tests.lower_fixtures import quick_config

CENTRE = np.array([0.0, 200.0, 0.0])


class Rig:
    def __init__(self, cfg) -> None:
        self.sim = SimRobot(cfg, make_scene(cfg, 1, 2))
        self.loop = ControlLoop(cfg, self.sim, self.sim.clock, wait=self._wait)
        self.events: list[tuple[str, dict]] = []
        self.loop.bus.subscribe(lambda topic, _t, p: self.events.append((topic, to_json(p))))
        self.k = 0

    def _wait(self, dt: float) -> None:
        self.sim.advance_to(self.sim.clock.now_s() + dt)

    def run(self, n: int) -> int:
        """n frames at 100 Hz of sim time with the hand at the box's centre; returns the commands sent."""
        before = self.loop.stats.commands
        for _ in range(n):
            self.k += 1
            self._wait(0.01)
            self.loop.on_frame(frame(int(1e9 + self.k * 1e4), CENTRE, 0.0, fid=self.k))
        return self.loop.stats.commands - before

    def stops(self) -> list[dict]:
        return [p for t, p in self.events if t == "stop"]


@pytest.fixture
def rig(config) -> Rig:
    r = Rig(config)
    r.loop.start()
    return r


def test_no_mode_request_releases_the_stop_only_reset_does(rig):
    loop, sim = rig.loop, rig.sim
    loop.set_mode("ready")
    assert rig.run(150) == 150  # moving toward the ready pose
    loop.emergency_stop()
    assert loop.modes.mode == "stopped" and loop.stop_cause == CAUSE_ESTOP
    assert rig.stops()[-1] == {"latched": True, "cause": CAUSE_ESTOP}
    for request in (
        lambda: loop.set_mode("ready"),
        lambda: loop.set_mode("zero"),
        lambda: loop.set_mode("drop"),
        lambda: loop.set_collaborative(True),
    ):
        with pytest.raises(StopLatched, match=CAUSE_ESTOP):
            request()
        assert loop.modes.mode == "stopped"
    assert rig.run(100) == 0  # nothing is sent while stopped
    rest = np.array(sim.joints_deg())
    assert rig.loop.reset(by="test operator") == CAUSE_ESTOP
    assert rig.stops()[-1] == {"latched": False, "cleared": CAUSE_ESTOP, "by": "test operator"}
    assert loop.modes.mode == "idle" and not loop.modes.collaborative and not sim.stopped
    assert rig.run(100) == 0  # idle: held, nothing sent
    moved = float(np.max(np.abs(np.array(sim.joints_deg()) - rest)))
    print(f"largest joint motion over the reset and 1 s of idle: {moved:.4f} deg")
    assert moved < 0.05
    assert loop.reset() is None and loop.modes.mode == "idle"  # nothing to reset: nothing changes
    loop.set_mode("ready")
    assert rig.run(50) == 50 and loop.stats.limit_violations == 0
    assert [h[:2] for h in loop.modes.history if "stopped" in h[:2] or "idle" in h[:2]] == [
        ("ready", "stopped"),
        ("stopped", "idle"),
        ("idle", "ready"),
    ]


def test_a_new_stop_updates_the_cause_and_attach_detach_latch(rig, config):
    loop = rig.loop
    loop.emergency_stop(cause=f"{CAUSE_REMOTE_ESTOP} by op-b")
    loop.emergency_stop()
    assert loop.stop_cause == CAUSE_ESTOP  # the latest stop act
    loop.reset()
    other = SimRobot(config, make_scene(config, 1, 3))
    loop.attach(other, other.connect(), other.clock)
    assert loop.modes.mode == "stopped" and loop.stop_cause == CAUSE_CONNECTED
    with pytest.raises(StopLatched, match=CAUSE_CONNECTED):
        loop.set_mode("zero")
    loop.detach("disconnected")
    assert loop.stop_cause == "disconnected"
    with pytest.raises(ValueError, match="no robot is connected"):
        loop.reset()
    assert loop.modes.mode == "stopped"


def test_the_mode_machine_leaves_stopped_only_by_reset():
    m = ModeMachine(mode="ready", collaborative=True)
    m.change("stopped", "e-stop button")
    for to in ("zero", "ready", "drop", "idle"):
        with pytest.raises(StopLatched):
            m.change(to, "operator")
    assert m.reset() == "e-stop button" and m.mode == "idle" and not m.collaborative
    assert m.stop_cause is None and m.change("ready")


def test_the_direct_dynamixel_bus_latches_on_the_host_and_its_reset_writes_nothing(tmp_path):
    from palmpick.robots.dynamixel import open_bus
    from palmpick.robots.lower.emulator import start_emulator

    cfg = quick_config()
    log = tmp_path / "writes.log"
    with start_emulator(cfg, servos_only=True, exec_log=str(log)) as emu:
        robot = open_bus(emu.port, cfg, 50.0)
        try:
            assert not robot.connect().stopped
            robot.stop()
            assert robot.state().stopped
            writes = log.read_text().splitlines()
            with pytest.raises(RobotStopped):
                robot.command_joints((100.0, 90.0, 0.0, 0.0), 30.0)
            robot.reset_stop()
            assert log.read_text().splitlines() == writes  # neither the refusal nor the reset wrote
            assert not robot.state().stopped
            robot.command_joints((100.0, 90.0, 0.0, 0.0), 30.0)
            assert len(log.read_text().splitlines()) == len(writes) + 1  # one SYNC_WRITE of the goals
        finally:
            robot.close()
