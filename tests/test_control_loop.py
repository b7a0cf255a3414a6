"""The control loop on the simulated robot: modes, every hold rule, the pick, stop, park, clutch, stop-and-wait."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from palmpick.control.loop import ControlLoop
from palmpick.control.modes import StopLatched
from palmpick.control.payloads import to_json
from palmpick.robots.sim.drive import DriveStats, take_frame
from palmpick.robots.sim.robot import SimRobot
from palmpick.robots.sim.scene import make_scene
from tests.control_frames import FPS, double_tap_dip, frame, no_hand, palm_for_target

T0 = 7_000_000_000
CENTRE = np.array([0.0, 200.0, 0.0])


class Rig:
    def __init__(self, config, n_fruits=2, seed=7, **loop_kw):
        self.cfg = config
        self.scene = make_scene(config, n_fruits, seed)
        self.sim = SimRobot(config, self.scene)
        self.loop = ControlLoop(
            config,
            self.sim,
            self.sim.clock,
            wait=lambda dt: self.sim.advance_to(self.sim.clock.now_s() + dt),
            **loop_kw,
        )
        self.events = []
        self.loop.bus.subscribe(lambda topic, ts, p: self.events.append((topic, ts, to_json(p))))
        self.commands = []
        self.stats = DriveStats()
        self.k = 0
        self.loop.start()

    @property
    def t(self):
        return self.sim.clock.now_s()

    def feed(self, make, seconds):
        """make(t) -> HandFrame stamped T0 + t; runs for `seconds` of frames at 110 Hz."""
        out = []
        for _ in range(int(round(seconds * FPS))):
            self.k += 1
            t = self.k / FPS
            f = make(t)
            before = self.loop.stats.commands
            take_frame(self.loop, self.sim, f, T0, self.stats)
            if self.loop.stats.commands > before:
                out.append({**to_json(self.loop.latest["joints/command"]), "t": self.sim.clock.now_s()})
        self.commands += out
        return out

    def hold_at(self, palm, seconds, **kw):
        return self.feed(lambda t: frame(T0 + int(t * 1e6), palm, fid=self.k, **kw), seconds)

    def ready(self):
        self.loop.set_mode("ready")
        self.hold_at(CENTRE, 3.0)
        assert self.loop.tracking


def assert_speed_ok(rig, cmds):
    q = np.array([c["joints_deg"] for c in cmds])
    lim = rig.cfg.arm.limits_deg
    assert np.all(q >= lim[:, 0]) and np.all(q <= lim[:, 1])
    step = np.abs(np.diff(q, axis=0))
    # the loop's clock is the physics' (2 ms steps): frames 9.1 ms apart are 8 or 10 ms apart on it
    dt = np.diff([c["t"] for c in cmds])[:, None]
    bound = rig.loop.safety.speed_bound() * np.minimum(dt, rig.cfg.safety.max_step_dt_s)
    assert np.all(step <= bound * 1.0001 + 1e-9)


def test_start_up_ramps_from_where_the_arm_is_to_the_ready_pose(config):
    rig = Rig(config)
    assert rig.loop.modes.mode == "zero"
    rig.loop.set_mode("ready")
    cmds = rig.hold_at(CENTRE, 3.0)
    first = np.array(cmds[0]["joints_deg"])
    # first command one speed-bounded step from the zero pose (90, 90, 0, 0), never the target itself
    assert np.max(np.abs(first - config.arm.zero_pose_deg)) <= 60.0 * 0.01 + 1e-6
    assert_speed_ok(rig, cmds)
    assert rig.loop.tracking
    assert np.allclose(rig.sim.joints_deg(), rig.loop.ready_deg, atol=1.0)
    assert ("mode", 0, {"mode": "ready", "collaborative": True}) in rig.events
    assert rig.loop.stats.limit_violations == 0


def test_ready_pose_is_the_box_centre_mapped(config):
    from palmpick.arm.kinematics import fk
    from palmpick.mapping import Mapper

    rig = Rig(config)
    assert np.allclose(fk(config.arm, rig.loop.ready_deg), Mapper(config.mapping).centre_target(), atol=1e-9)


def test_tracks_the_hand_to_a_fruit(config):
    rig = Rig(config)
    rig.ready()
    fruit = rig.sim.fruit_positions()[0]
    rig.hold_at(palm_for_target(fruit), 4.0)
    from palmpick.arm.kinematics import fk

    assert (
        np.linalg.norm(fk(config.arm, rig.sim.joints_deg()) - fruit) < 0.01
    )  # within 1 cm after the filters
    assert_speed_ok(rig, rig.commands)


@pytest.mark.parametrize(
    "make,reason",
    [
        (lambda t: no_hand(T0 + int(t * 1e6)), "hand_lost"),
        (lambda t: frame(T0 + int(t * 1e6), (40.0, 240.0, 20.0), confidence=0.05), "low_confidence"),
        (lambda t: frame(T0 + int(t * 1e6), (200.0, 240.0, 20.0)), "out_of_box"),
        (lambda t: frame(T0 + int(t * 1e6), (float("nan"), 240.0, 20.0)), "bad_frame"),
    ],
)
def test_hold_rules(config, make, reason):
    rig = Rig(config)
    rig.ready()
    q0 = np.array(rig.sim.joints_deg())
    cmds = rig.feed(make, 1.0)
    assert all(c["held"] and c["reason"] == reason for c in cmds)
    assert np.allclose(rig.sim.joints_deg(), q0, atol=0.5)
    assert ("safety", rig.events[-1][1], {"hold": reason}) in rig.events


def test_hand_coming_back_elsewhere_moves_at_limited_speed(config):
    rig = Rig(config)
    rig.ready()
    rig.feed(lambda t: no_hand(T0 + int(t * 1e6)), 1.0)
    far = palm_for_target(rig.sim.fruit_positions()[1])
    cmds = rig.hold_at(far, 2.0)
    assert_speed_ok(rig, rig.commands)
    assert any(not c["held"] for c in cmds)


def test_unreachable_target_holds_the_last_good_pose_and_says_so(config):
    # a box mapped to a sector whose inner radius the arm cannot reach with a level gripper
    cfg = dataclasses.replace(config, mapping=dataclasses.replace(config.mapping, r_near_m=0.05, r_far_m=0.6))
    rig = Rig(cfg)
    rig.ready()
    good = np.array(rig.sim.joints_deg())
    cmds = rig.hold_at((0.0, 200.0, 73.0), 1.0)  # nearest face: r = 0.05 m
    assert cmds[-1]["held"] and cmds[-1]["reason"].startswith("unreachable:")
    target = [p for tpc, _, p in rig.events if tpc == "target"][-1]
    assert target["reachable"] is False and target["reason"] is not None
    assert np.max(np.abs(np.array(rig.sim.joints_deg()) - good)) < 3.0


def do_double_tap(rig, palm, after_s=0.5):
    start = rig.k / FPS
    return rig.feed(
        lambda t: frame(T0 + int(t * 1e6), palm, double_tap_dip(t, start + after_s), fid=rig.k), 1.2
    )


def test_double_tap_at_a_fruit_picks_it_into_the_basket(config):
    rig = Rig(config)
    rig.ready()
    palm = palm_for_target(rig.sim.fruit_positions()[0])
    rig.hold_at(palm, 4.0)
    do_double_tap(rig, palm)
    assert rig.loop.modes.mode == "drop"
    picks = [p for tpc, _, p in rig.events if tpc == "pick"]
    assert picks[0]["accepted"] is True
    rig.hold_at(palm, 14.0)
    assert rig.loop.modes.mode == "ready"
    rec = rig.loop.picks[0]
    assert rec.result == "done" and rec.fruit_held is True
    assert 300 < rec.double_tap_ms < 700 and rec.response_ms == pytest.approx(0.92)
    assert rig.sim.in_basket()[0] and not rig.sim.in_basket()[1]
    modes = [p["mode"] for tpc, _, p in rig.events if tpc == "mode" and "mode" in p]
    # the pick's drop mode, then ready again once it is done (and ready once more when the arm is back)
    assert modes[modes.index("drop") :][:2] == ["drop", "ready"] and modes.count("drop") == 1
    assert rig.loop.stats.limit_violations == 0 and rig.sim.violations == {"position": 0, "speed": 0}


def test_fruit_dropping_button_runs_the_pick_under_the_same_refusals(config):
    rig = Rig(config)
    with pytest.raises(ValueError, match="picking ready"):
        rig.loop.set_mode("drop")  # from zero mode: no
    rig.ready()
    palm = palm_for_target(rig.sim.fruit_positions()[0])
    rig.loop.set_setting("moving_speed_deg_s", 10.0)
    rig.hold_at(palm, 0.3)
    with pytest.raises(ValueError, match="pick refused: far_from_target"):
        rig.loop.set_mode("drop")
    rig.loop.set_setting("moving_speed_deg_s", 60.0)
    rig.hold_at(palm, 4.0)
    rig.loop.set_mode("drop")
    assert rig.loop.modes.mode == "drop" and rig.sim.pick.running
    rig.hold_at(palm, 14.0)
    assert rig.loop.modes.mode == "ready" and rig.sim.in_basket()[0]


def test_no_pick_while_far_from_the_target(config):
    rig = Rig(config)
    rig.ready()
    palm = palm_for_target(rig.sim.fruit_positions()[0])
    rig.loop.set_setting("moving_speed_deg_s", 10.0)  # a slow arm: 28 deg to go take it 2.8 s
    rig.hold_at(palm, 0.05)  # the hand is there, the arm is not yet
    do_double_tap(rig, palm, after_s=0.25)
    rec = rig.loop.picks[0]
    assert not rec.accepted and rec.refusal == "far_from_target"
    assert rig.loop.modes.mode == "ready" and rig.sim.pick.phase == "idle"


def test_no_pick_from_an_unsure_hand(config):
    rig = Rig(config)
    rig.ready()
    palm = palm_for_target(rig.sim.fruit_positions()[0])
    rig.hold_at(palm, 4.0)
    start = rig.k / FPS
    rig.feed(lambda t: frame(T0 + int(t * 1e6), palm, double_tap_dip(t, start + 0.5), confidence=0.05), 1.2)
    assert rig.loop.picks and not rig.loop.picks[-1].accepted
    assert rig.loop.picks[-1].refusal == "holding:low_confidence"
    assert rig.sim.pick.phase == "idle"


def test_no_second_pick_while_one_runs(config):
    rig = Rig(config)
    rig.ready()
    palm = palm_for_target(rig.sim.fruit_positions()[0])
    rig.hold_at(palm, 4.0)
    do_double_tap(rig, palm)
    assert rig.loop.modes.mode == "drop"
    n = len(rig.loop.picks)
    do_double_tap(rig, palm)  # the loop does not even listen during the pick: no trigger, no command
    assert len(rig.loop.picks) == n
    assert rig.sim.pick.picks_done == 0 and rig.sim.pick.running


def test_emergency_stop_during_a_pick(config):
    rig = Rig(config)
    rig.ready()
    palm = palm_for_target(rig.sim.fruit_positions()[0])
    rig.hold_at(palm, 4.0)
    do_double_tap(rig, palm)
    while not rig.sim.state().knife_on:
        rig.hold_at(palm, 0.02)
    rig.loop.emergency_stop()
    st = rig.sim.state()
    assert not st.knife_on and st.pick_phase == "aborted" and rig.loop.modes.mode == "stopped"
    n = rig.loop.stats.commands
    q = np.array(rig.sim.joints_deg())
    rig.hold_at(CENTRE, 1.0)
    assert rig.loop.stats.commands == n  # nothing is sent while stopped
    assert np.allclose(rig.sim.joints_deg(), q, atol=0.3)
    with pytest.raises(StopLatched, match="e-stop button"):
        rig.loop.set_mode("ready")  # no mode request leaves the latched stop
    assert rig.loop.reset() == "e-stop button"  # the operator's explicit Reset
    assert rig.loop.modes.mode == "idle" and not rig.loop.modes.collaborative
    rig.hold_at(CENTRE, 1.0)
    assert rig.loop.stats.commands == n  # the reset itself starts nothing
    assert np.allclose(rig.sim.joints_deg(), q, atol=0.3)
    rig.loop.set_mode("ready")  # then the operator picks a mode
    cmds = rig.hold_at(CENTRE, 4.0)
    assert_speed_ok(rig, cmds)


def test_zero_mode_and_park(config):
    rig = Rig(config)
    rig.ready()
    rig.loop.set_mode("zero")
    cmds = rig.hold_at(CENTRE, 3.0)
    assert_speed_ok(rig, cmds)
    # every servo at its zero (the arm straight up), the elbow kept the 0.5 deg margin inside its limit at 0
    zero = np.clip(config.arm.zero_pose_deg, rig.loop.safety.lo, rig.loop.safety.hi)
    assert np.allclose(zero, [90.0, 90.0, -0.5, 0.0])
    assert np.allclose(rig.sim.joints_deg(), zero, atol=0.35)
    rig.loop.set_mode("ready")
    rig.hold_at(CENTRE, 3.0)
    assert rig.loop.park()
    assert np.allclose(rig.sim.joints_deg(), zero, atol=0.35)


def test_collaborative_switch_off_holds(config):
    rig = Rig(config)
    rig.ready()
    rig.loop.set_collaborative(False)
    cmds = rig.hold_at(palm_for_target(rig.sim.fruit_positions()[0]), 1.0)
    assert all(c["held"] and c["reason"] == "collaborative_off" for c in cmds)


def test_clutch_freezes_and_reanchors_without_a_jump(config):
    rig = Rig(config, mapping="clutch")
    rig.ready()
    with pytest.raises(ValueError):
        ControlLoop(config, rig.sim, rig.sim.clock, mapping="nope")
    rig.loop.set_setting("clutch", True)
    q0 = np.array(rig.sim.joints_deg())
    far = CENTRE + [60.0, 0, 0]
    # the operator re-centres: the hand slides 60 mm right while the clutch is held, then rests
    cmds = rig.feed(
        lambda t: frame(T0 + int(t * 1e6), CENTRE + [60.0 * min(1.0, t % 100), 0, 0], fid=rig.k), 1.5
    )
    cmds = rig.hold_at(far, 0.5)
    assert all(c["reason"] == "clutch" for c in cmds)
    assert np.max(np.abs(np.array(rig.sim.joints_deg()) - q0)) < 0.3
    rig.loop.set_setting("clutch", False)
    rig.hold_at(far, 0.5)  # re-anchored here: the arm does not chase the hand's new absolute place
    assert np.max(np.abs(np.array(rig.sim.joints_deg()) - q0)) < 1.0
    rig.hold_at(far + [-40.0, 0, 0], 3.0)  # 40 mm left of the anchor: the waist turns toward 150 deg
    assert rig.sim.joints_deg()[0] > q0[0] + 5
    assert_speed_ok(rig, rig.commands)


def test_fist_is_the_clutch_gesture(config):
    rig = Rig(config, mapping="clutch")
    rig.ready()
    q0 = np.array(rig.sim.joints_deg())
    far = CENTRE + [50.0, 0, 0]
    # a fist, the hand moves 50 mm right and rests: the arm stays
    rig.feed(lambda t: frame(T0 + int(t * 1e6), CENTRE + [50.0 * min(1.0, t % 100), 0, 0], grab=0.95), 1.2)
    cmds = rig.hold_at(far, 0.5, grab=0.95)
    assert all(c["reason"] == "clutch" for c in cmds)
    rig.hold_at(far, 0.5, grab=0.6)  # between release and engage thresholds: still held
    assert np.max(np.abs(np.array(rig.sim.joints_deg()) - q0)) < 0.3
    rig.hold_at(far, 0.5, grab=0.1)  # the hand opens: re-anchored here, no jump
    assert np.max(np.abs(np.array(rig.sim.joints_deg()) - q0)) < 1.0
    rig.hold_at(far + [40.0, 0, 0], 3.0)  # 40 mm right: the waist turns toward 30 deg
    assert rig.sim.joints_deg()[0] < q0[0] - 5


def test_moving_speed_setting_applies(config):
    rig = Rig(config)
    rig.loop.set_setting("moving_speed_deg_s", 20.0)
    rig.loop.set_mode("ready")
    cmds = rig.hold_at(CENTRE, 1.0)
    q = np.array([c["joints_deg"] for c in cmds])
    assert np.max(np.abs(np.diff(q, axis=0))) <= 20.0 * 0.01 + 1e-9
    with pytest.raises(ValueError):
        rig.loop.set_setting("moving_speed_deg_s", float("nan"))


def test_stop_and_wait_takes_a_frame_only_after_the_ack(config):
    slow = dataclasses.replace(config, bus=dataclasses.replace(config.bus, baud=57_600))
    rig = Rig(slow, loop_mode="stop_and_wait")
    rig.loop.set_mode("ready")
    rig.hold_at(CENTRE, 2.0)
    # 92 bytes at 57600 baud = 16 ms per acknowledgement > the 9.1 ms frame period: every other frame waits
    assert rig.stats.dropped_waiting == pytest.approx(rig.stats.frames / 2, abs=3)
    assert rig.loop.stats.limit_violations == 0


def test_sensitivity_is_a_gain_about_the_box_centre(config):
    from palmpick.arm.kinematics import fk
    from palmpick.mapping import Mapper

    rig = Rig(config)
    rig.ready()
    palm = CENTRE + np.array([20.0, 10.0, -15.0])
    rig.loop.set_setting("sensitivity", 2.0)
    cmds = rig.hold_at(palm, 4.0)
    # with gain 2 the arm goes where a hand twice as far from the centre would send it at gain 1
    expected = Mapper(config.mapping).map(CENTRE + 2.0 * (palm - CENTRE)).target_m
    assert np.linalg.norm(fk(config.arm, rig.sim.joints_deg()) - expected) < 0.01
    assert_speed_ok(rig, cmds)  # the new gain moved the arm at limited speed, no jump
    for bad in (float("nan"), 0.0, 5.0, "fast"):
        with pytest.raises(ValueError):
            rig.loop.set_setting("sensitivity", bad)
    assert rig.loop.sensitivity == 2.0  # a refused value changes nothing


def test_harvest_gesture_setting_changes_the_trigger(config):
    rig = Rig(config)
    rig.loop.set_setting("trigger_gesture", "pinch")
    assert rig.loop.trigger.cfg.gesture == "pinch"
    with pytest.raises(ValueError):
        rig.loop.set_setting("trigger_gesture", "wave")
    assert rig.loop.trigger.cfg.gesture == "pinch"


def test_a_keepout_box_added_at_run_time_holds_the_arm_out_of_it(config):
    from palmpick.arm.kinematics import fk

    rig = Rig(config)
    rig.ready()
    fruit = np.asarray(rig.sim.fruit_positions()[0])
    # a box around the fruit: the hand points into it, the arm must stop short and say why
    lo, hi = (fruit - 0.04).tolist(), (fruit + 0.04).tolist()
    rig.loop.set_setting("keepout_add", {"name": "nest", "min_m": lo, "max_m": hi})
    rig.hold_at(palm_for_target(fruit), 3.0)
    holds = [p["hold"] for topic, _, p in rig.events if topic == "safety"]
    assert "keepout:nest" in holds
    assert rig.loop.safety.keepout.violation(rig.sim.joints_deg()) is None
    assert np.linalg.norm(fk(config.arm, rig.sim.joints_deg()) - fruit) > 0.04
    # a box around where the arm stands is refused: it could never move out
    tip = fk(config.arm, rig.sim.joints_deg())
    with pytest.raises(ValueError, match="inside"):
        rig.loop.set_setting(
            "keepout_add", {"name": "here", "min_m": (tip - 0.05).tolist(), "max_m": (tip + 0.05).tolist()}
        )
    with pytest.raises(ValueError, match="keepout_add"):
        rig.loop.set_setting("keepout_add", {"name": "bad", "min_m": [0, 0], "max_m": [1, 1, 1]})
    with pytest.raises(ValueError, match="already"):
        rig.loop.set_setting("keepout_add", {"name": "nest", "min_m": [0, 0, 1], "max_m": [1, 1, 2]})
    assert [b.name for b in rig.loop.safety.cfg.keepout] == [*(b.name for b in config.safety.keepout), "nest"]
    # the robot config's boxes cannot be removed from the page; the run-time one can
    with pytest.raises(ValueError, match="config"):
        rig.loop.set_setting("keepout_remove", "basket")
    rig.loop.set_setting("keepout_remove", "nest")
    assert [b.name for b in rig.loop.safety.cfg.keepout] == [b.name for b in config.safety.keepout]
    rig.hold_at(palm_for_target(fruit), 4.0)
    assert np.linalg.norm(fk(config.arm, rig.sim.joints_deg()) - fruit) < 0.01  # free to reach it again
