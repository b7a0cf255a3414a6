"""The safety property at the loop's input: hostile HandFrame streams that are mostly motion inside the box
(reaches, jumps between corners, the hand lost and back, unsure or out of the box, NaN bursts, device stamps
that stall, step back, repeat or swap, the host falling silent) through the whole loop into the MuJoCo robot.
Every command stays inside the joint limits less the margin, steps no faster than the servo and the moving
speed allow, and moves along a path clear of the keep-out volumes; the simulated arm never leaves its limits
nor exceeds its servos' top speed; and the streams move the arm: of the frames that could move it, at least
80 % do (the count is printed and in the test report)."""

from __future__ import annotations

import contextlib
import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from palmpick.arm.kinematics import fk
from palmpick.arm.selection import solve
from palmpick.control.loop import ControlLoop
from palmpick.mapping import Mapper
from palmpick.robots.sim.robot import SimRobot
from palmpick.robots.sim.scene import make_scene
from tests import hostile_streams as hs
from tests.control_frames import frame, no_hand

T0 = 3_000_000_000


def test_hostile_streams_move_the_arm_and_never_break_limits_speed_or_keepout(config, record_property):
    lim = config.arm.limits_deg
    margin = config.safety.limit_margin_deg
    lo, hi = lim[:, 0] + margin, lim[:, 1] - margin
    mapper = Mapper(config.mapping)
    scene = make_scene(config, 0, 0)
    tally = hs.MoveTally()
    unreachable = [0]
    held_by_volume = [0]
    filtered = [0]  # frames whose raw palm was more than 1 mm off but the filter held the target
    published: dict[str, np.ndarray] = {}
    physics = [0, 0]  # physics steps of the simulated arm beyond a limit, above a servo's top speed

    @settings(
        max_examples=20,
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=[HealthCheck.too_slow],
    )
    @given(
        segments=hs.streams,
        speed=st.one_of(st.floats(5.0, 60.0), st.floats(60.0, 1000.0)),
        start=hs.inside,
        post=st.one_of(st.none(), hs.inside),
    )
    def run(segments, speed, start, post):
        sim = SimRobot(config, scene)
        loop = ControlLoop(config, sim, sim.clock)
        loop.bus.subscribe(
            lambda topic, _ts, p: (
                published.__setitem__("target", np.asarray(p.target_m)) if topic == "target" else None
            )
        )
        loop.start()
        loop.set_setting("moving_speed_deg_s", speed)
        loop.set_collaborative(True)
        loop.tracking = True  # steer from the first frame: the hardest case (no ramp to the ready pose first)
        if post is not None:  # a run-time box in the working region (the operator's), unless the arm is in it
            c = np.asarray(mapper.map(hs.BOX_CENTRE + np.asarray(post) * hs.BOX_HALF).target_m)
            box = {"name": "post", "min_m": (c - 0.05).tolist(), "max_m": (c + 0.05).tolist()}
            with contextlib.suppress(ValueError):
                loop.set_setting("keepout_add", box)
        vmax = np.minimum(config.arm.max_speed_deg_s, speed)
        prev, t_prev = np.array(sim.joints_deg()), sim.clock.now_s()
        fed_us = None  # the last device stamp the filter took (it takes only later ones)
        last_host = sim.clock.now_s()
        for k, f in enumerate(hs.expand(segments, start)):
            sim.advance_to(f.host_s)
            present = np.array(sim.joints_deg())
            now = sim.clock.now_s()
            ts = T0 + int(round(f.device_s * 1e6))
            fr = no_hand(ts, k) if f.palm is None else frame(ts, f.palm, confidence=f.confidence, fid=k)
            published.clear()
            cmd = loop.on_frame(fr)
            # could this frame move the arm: a finite palm inside the box from a sure hand, both clocks
            # advancing, a reachable target more than 1 mm (frame {4}) from where the arm is, nothing held
            finite = f.palm is not None and all(math.isfinite(c) for c in f.palm)
            sure = finite and f.confidence >= config.safety.min_confidence
            inside = sure and bool(np.all(np.abs(np.asarray(f.palm) - hs.BOX_CENTRE) < hs.BOX_HALF))
            steerable = sure and bool(
                np.all(
                    np.abs(np.asarray(f.palm) - hs.BOX_CENTRE) <= hs.BOX_HALF + config.safety.hand_margin_mm
                )
            )
            advancing = fed_us is None or ts > fed_us
            could = inside and advancing and now > last_host
            if could:
                # the target the loop steers to this frame: the filtered palm through eq. 28 (the filter's
                # dead zone and spike hold keep it from the raw palm's; those frames are the filter's to hold)
                target = published.get("target")
                raw = np.asarray(mapper.map(f.palm).target_m)
                if target is None:
                    filtered[0] += 1
                    could = False
                elif solve(config.arm, target, present).joints_deg is None:
                    unreachable[0] += 1  # the arm must hold short of it: not a step that could move it
                    could = False
                else:
                    far = float(np.linalg.norm(target - fk(config.arm, present))) > 1e-3
                    raw_far = float(np.linalg.norm(raw - fk(config.arm, present))) > 1e-3
                    filtered[0] += raw_far and not far
                    could = far
                    if far and cmd is not None and (cmd.reason or "").startswith("keepout:"):
                        # a hold in force, if true: the target, or the bounded step toward it, is in a volume
                        qt = np.asarray(solve(config.arm, target, prev).joints_deg)
                        bound = vmax * min(now - t_prev, config.safety.max_step_dt_s)
                        step = prev + np.clip(np.clip(qt, lo, hi) - prev, -bound, bound)
                        ko = loop.safety.keepout
                        assert ko.violation(qt) or ko.motion_violation(prev, step, cmd.speed_deg_s), cmd
                        held_by_volume[0] += 1
                        could = False
            if steerable and advancing:
                fed_us = ts
            last_host = now
            moved = False
            if cmd is not None:
                q = np.asarray(cmd.joints_deg)
                assert np.all(np.isfinite(q))
                assert np.all(q >= lim[:, 0]) and np.all(q <= lim[:, 1]), f"{q} outside the joint limits"
                # inside the limits less the margin, or (an arm that starts in the margin: the zero pose has the
                # elbow at its limit, eq. 21) no further into it than the command before
                out_now = np.maximum(lo - q, 0) + np.maximum(q - hi, 0)
                out_before = np.maximum(lo - prev, 0) + np.maximum(prev - hi, 0)
                assert np.all(out_now <= out_before + 1e-9), f"{q} further into the limit margin than {prev}"
                allowed = vmax * min(now - t_prev, config.safety.max_step_dt_s)
                assert np.all(np.abs(q - prev) <= allowed + 1e-9), f"step {q - prev} beyond {allowed}"
                assert cmd.speed_deg_s <= float(np.max(vmax)) + 1e-9
                assert loop.safety.keepout.motion_violation(prev, q, cmd.speed_deg_s) is None
                moved = bool(np.max(np.abs(q - prev)) > 0)
                prev, t_prev = q, now
            tally.add(could, moved)
        assert loop.stats.limit_violations == 0
        if speed <= config.safety.moving_speed_deg_s:
            # at the configured speed and below, the simulated arm itself stays inside its limits and under its
            # servos' top speed; faster, its dynamics overshoot (test_the_simulated_arm_at_top_speed..., below)
            assert sim.violations == {"position": 0, "speed": 0}
        physics[0] += sim.violations["position"]
        physics[1] += sim.violations["speed"]

    run()
    text = tally.report(record_property, "loop")
    record_property("loop_unreachable_targets", unreachable[0])
    print(f"loop: {unreachable[0]} frames pointed at a target with no IK solution (held)")
    record_property("loop_held_by_a_volume", held_by_volume[0])
    print(f"loop: {held_by_volume[0]} frames held short of a keep-out volume")
    record_property("loop_held_by_the_filter", filtered[0])
    print(
        f"loop: {filtered[0]} frames whose palm moved but the filter (dead zone, spike hold) held the target"
    )
    record_property("sim_steps_beyond_a_limit_above_the_configured_speed", physics[0])
    record_property("sim_steps_above_top_speed_above_the_configured_speed", physics[1])
    print(
        f"sim above the configured speed: {physics[0]} physics steps beyond a limit, {physics[1]} above top speed"
    )
    # not vacuous: the drawn streams (483-1208 such frames over the runs seen) gave hundreds of chances
    assert tally.eligible >= 300, f"the streams gave too few frames that could move the arm: {text}"
    assert tally.eligible >= 2 * filtered[0], (
        f"the filter held most of the stream: {filtered[0]} frames; {text}"
    )
    assert tally.fraction >= 0.8, text
    assert held_by_volume[0] > 0, (
        "no stream drove the arm at a keep-out volume: the keep-out check went untested"
    )


def test_the_simulated_arm_at_top_speed_stays_inside_its_limits_and_under_its_top_speed(
    config, record_property
):
    """The hard case for the servo model (robots/sim/servo.py): the shoulder swings down at its top speed to a
    goal a few degrees above its limit. It must really run at top speed and end near that limit (else the
    bounds below hold vacuously), and never pass the limit nor its top speed."""
    sim = SimRobot(config, make_scene(config, 0, 0))
    lo = config.arm.limits_deg[:, 0]
    closest = np.full(4, np.inf)  # each joint's least distance to its lower limit
    loop = ControlLoop(config, sim, sim.clock)
    loop.start()
    loop.set_setting("moving_speed_deg_s", 1000.0)  # the settings window's top: the servos' own speeds
    loop.set_collaborative(True)
    loop.tracking = True
    # from the box's right edge straight to its right-bottom-far corner (waist 30 deg, r 0.44 m, z -0.09 m)
    for k, f in enumerate(hs.expand([("jump", (0.97, -0.97, -0.97), 60)], (0.94, 0.0, 0.0))):
        sim.advance_to(f.host_s)
        loop.on_frame(frame(T0 + int(round(f.device_s * 1e6)), f.palm, fid=k))
        closest = np.minimum(closest, np.asarray(sim.joints_deg()) - lo)
    record_property("sim_worst_speed_ratio", round(sim.max_speed_ratio, 4))
    record_property("shoulder_closest_to_its_lower_limit_deg", round(float(closest[1]), 2))
    print(f"top speed: worst ratio {sim.max_speed_ratio:.4f}, shoulder {closest[1]:.2f} deg above its limit")
    assert sim.max_speed_ratio > 0.95, f"the arm never ran near its top speed ({sim.max_speed_ratio:.2f})"
    assert closest[1] < 5.0, f"the shoulder stayed {closest[1]:.1f} deg from its limit: not the hard case"
    assert loop.stats.limit_violations == 0  # every command was inside the limits and the speed bound
    assert sim.violations == {"position": 0, "speed": 0}, f"worst speed ratio {sim.max_speed_ratio:.4f}"
