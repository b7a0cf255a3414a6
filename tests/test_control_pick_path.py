"""Keep-out along the pick's path, through the real loop into MuJoCo: a pick whose carry crosses a box is
refused before anything moves, one passing beside it runs; the check follows the synchronised motion the
servos really make (arm/motion.py), which the simulated arm confirms by entering the box when made to go."""

from __future__ import annotations

import numpy as np
import pytest

from palmpick.arm import motion
from palmpick.control.keepout import KeepOut
from palmpick.control.loop import ControlLoop
from palmpick.control.safety_config import KeepOutBox
from palmpick.robots.sim.drive import DriveStats, take_frame
from palmpick.robots.sim.robot import SimRobot
from palmpick.robots.sim.scene import make_scene
from tests.control_frames import FPS, frame, palm_for_target

T0 = 9_000_000_000
CENTRE = (0.0, 200.0, 0.0)


class Rig:
    """The loop on a MuJoCo arm with no fruit, tracking a hand held at the box's centre (the ready pose)."""

    def __init__(self, config):
        self.sim = SimRobot(config, make_scene(config, 0, 0))
        self.loop = ControlLoop(config, self.sim, self.sim.clock)
        self.stats = DriveStats()
        self.k = 0
        self.poses: list[np.ndarray] = []  # the measured arm at every frame
        self.loop.start()
        self.loop.set_mode("ready")
        self.hold(3.0)
        assert self.loop.tracking

    def hold(self, seconds, palm=CENTRE):
        for _ in range(int(round(seconds * FPS))):
            self.k += 1
            f = frame(T0 + int(self.k / FPS * 1e6), palm, fid=self.k)
            take_frame(self.loop, self.sim, f, T0, self.stats)
            self.poses.append(np.array(self.sim.joints_deg()))

    def add_box(self, name, centre, half):
        c = np.asarray(centre, dtype=float)
        box = {"name": name, "min_m": (c - half).tolist(), "max_m": (c + half).tolist()}
        self.loop.set_setting("keepout_add", box)
        return KeepOutBox(name, tuple(box["min_m"]), tuple(box["max_m"]))

    def planned(self):
        plan = self.loop._pick_plan.planned_path(self.sim.joints_deg(), tuple(self.loop.ready_deg))
        return [np.asarray(p) for p in plan]


def _only(config, box: KeepOutBox) -> KeepOut:
    """A keep-out check of this one box, the config's link radius and ground."""
    from dataclasses import replace

    return KeepOut(config.arm, replace(config.safety, keepout=(box,)))


def _on_the_swing(config, waist_deg, dz=0.0):
    """Where the jaws are at the tucked carry pose (carry_via_deg) at this waist angle, raised by dz."""
    from palmpick.arm.kinematics import fk

    return fk(config.arm, [waist_deg, *config.pick.carry_via_deg]) + np.array([0.0, 0.0, dz])


def test_a_pick_whose_carry_crosses_a_keepout_box_is_refused_one_beside_it_runs(config):
    rig = Rig(config)
    # the carry swings the tucked arm from the hold's waist (90 deg) to the basket's (10 deg); a post at
    # waist 50 deg stands on that swing, though neither waypoint is in it
    post = rig.add_box("post", _on_the_swing(config, 50.0), 0.02)
    plan = rig.planned()
    assert all(_only(config, post).violation(p) is None for p in plan)
    with pytest.raises(ValueError, match="pick refused: keepout:post"):
        rig.loop.request_pick()
    assert rig.loop.picks[-1].refusal == "keepout:post" and not rig.loop.picks[-1].accepted
    assert rig.sim.pick.phase == "idle" and rig.loop.modes.mode == "ready"
    rig.hold(0.5)
    assert rig.sim.pick.phase == "idle"  # refused means nothing started, then or later

    # the same post raised so its face, inflated by the link radius, is 1 cm above the jaws' swing
    rig.loop.set_setting("keepout_remove", "post")
    lift = 0.02 + config.safety.link_radius_m + 0.01
    beside = rig.add_box("beside", _on_the_swing(config, 50.0, dz=lift), 0.02)
    n = len(rig.poses)
    rig.loop.request_pick()
    assert rig.loop.picks[-1].accepted and rig.loop.modes.mode == "drop"
    rig.hold(12.0)
    assert rig.loop.modes.mode == "ready" and rig.loop.picks[-1].result == "done"
    during = np.array(rig.poses[n:])
    waist = during[:, 0]
    assert waist.min() < 12.0  # the arm went to the basket (waist 10) and so swung past the box
    ko = _only(config, beside)
    hits = [i for i, h in enumerate(ko.violations(during)) if h is not None]
    assert hits == [], f"the simulated arm came within the link radius of the box at {during[hits[0]]}"
    assert rig.sim.violations == {"position": 0, "speed": 0}


def _equal_speed_poses(a, b, step=0.5):
    """Every joint at one speed until its own goal: the motion the keep-out check used to assume."""
    d = np.asarray(b) - np.asarray(a)
    s = np.arange(0.0, float(np.max(np.abs(d))) + step, step)[:, None]
    return np.asarray(a) + np.sign(d) * np.minimum(np.abs(d), s)


def test_the_path_check_follows_the_synchronised_motion_the_servos_make(config):
    rig = Rig(config)
    # the hand over a spot on the left (waist 130 deg, r 0.40 m, z 0.05 m): the pick starts from there
    th = np.radians(130.0)
    rig.hold(3.0, palm_for_target((0.40 * np.cos(th), 0.40 * np.sin(th), 0.05), config.mapping))
    hold = np.array(rig.sim.joints_deg())
    assert hold[0] == pytest.approx(130.0, abs=1.0)
    plan = rig.planned()
    speeds = [motion.servo_speeds(config.arm, a, b, 60.0) for a, b in zip(plan, plan[1:], strict=False)]
    sync = np.vstack([motion.path(a, b, v, 1.0) for a, b, v in zip(plan, plan[1:], speeds, strict=False)])
    equal = np.vstack([_equal_speed_poses(a, b, 1.0) for a, b in zip(plan, plan[1:], strict=False)])
    # out of the tree into the tucked pose the four joints move synchronised (arm/motion.py) and sweep
    # places the equal-speed motion (the elbow done first, then the wrist, the shoulder alone) never comes
    # near: a small ledge at the one farthest from the whole equal-speed pick
    ko_all = KeepOut(config.arm, config.safety)
    old = ko_all.points(equal).reshape(-1, 3)
    pts = ko_all.points(motion.path(plan[0], plan[1], speeds[0], 1.0)).reshape(-1, 3)  # hold -> tucked
    gap = np.array([np.min(np.linalg.norm(old - p, axis=1)) for p in pts])
    mid = pts[int(np.argmax(gap))]
    # the ledge (2 cm) inflated by the link radius reaches sqrt(3) (0.01 + r) from its centre at most
    assert gap.max() > np.sqrt(3) * (0.01 + config.safety.link_radius_m)
    ledge = KeepOutBox("ledge", tuple(mid - 0.01), tuple(mid + 0.01))
    ko = _only(config, ledge)
    assert ko.violation(equal) is None  # the old model let this pick through
    assert ko.violation(sync) == "ledge"
    rig.loop.set_setting("keepout_add", {"name": "ledge", "min_m": ledge.min_m, "max_m": ledge.max_m})
    with pytest.raises(ValueError, match="pick refused: keepout:ledge"):
        rig.loop.request_pick()
    assert rig.sim.pick.phase == "idle"

    # the physics agrees: the simulated arm, made to run that pick anyway, takes its jaws into the ledge
    sim = SimRobot(config, make_scene(config, 0, 0), initial_deg=hold)
    sim.command_joints(tuple(hold), 60.0)  # the moving speed the host sends: the pick moves at it
    sim.start_pick(return_deg=tuple(rig.loop.ready_deg))
    entered = None
    while sim.pick.phase not in ("done", "aborted") and entered is None:
        sim.advance_to(sim.clock.now_s() + 0.01)
        if ko.violation(sim.joints_deg()) == "ledge":
            entered = sim.pick.phase
    assert entered == "carrying"
