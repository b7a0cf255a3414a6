"""The safety property at the loop's input: hostile HandFrame streams (jumps, NaN, lost hands, low confidence,
out of the box, gaps and stalls in time) through the whole loop into the MuJoCo robot never give a command
outside the joint limits or faster than the servo and the moving speed allow, and the simulated arm never
leaves its limits nor exceeds its servos' top speed."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from palmpick.control.loop import ControlLoop
from palmpick.robots.sim.robot import SimRobot
from palmpick.robots.sim.scene import make_scene
from tests.control_frames import frame, no_hand

T0 = 3_000_000_000

coord = st.one_of(st.floats(-600, 600), st.just(math.nan), st.just(math.inf))
palm = st.tuples(coord, st.floats(-100, 600), coord)
event = st.one_of(
    st.tuples(st.just("hand"), palm, st.floats(0.0, 1.0)),  # a hand anywhere (a jump), any confidence
    st.tuples(st.just("lost"), st.none(), st.none()),
)
gap = st.one_of(st.just(1 / 110), st.floats(0.0005, 0.05), st.floats(0.05, 1.5))  # jitter, losses, stalls


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(events=st.lists(st.tuples(event, gap), min_size=5, max_size=60), speed=st.floats(5.0, 1000.0))
def test_hostile_streams_never_break_limits_or_speed(config, events, speed):
    sim = SimRobot(config, make_scene(config, 0, 0))
    loop = ControlLoop(config, sim, sim.clock)
    loop.start()
    loop.set_setting("moving_speed_deg_s", speed)
    loop.set_collaborative(True)
    loop.tracking = True  # steer from the first frame: the hardest case (no ramp to the ready pose first)
    lim = config.arm.limits_deg
    vmax = np.minimum(config.arm.max_speed_deg_s, speed)
    prev, t_prev = np.array(sim.joints_deg()), sim.clock.now_s()
    t = 0.0
    for (kind, p, conf), dt in events:
        t += dt
        sim.advance_to(t)
        ts = T0 + int(t * 1e6)
        f = frame(ts, p, confidence=conf) if kind == "hand" else no_hand(ts)
        cmd = loop.on_frame(f)
        now = sim.clock.now_s()
        if cmd is not None:
            q = np.asarray(cmd.joints_deg)
            assert np.all(np.isfinite(q))
            assert np.all(q >= lim[:, 0]) and np.all(q <= lim[:, 1])
            allowed = vmax * min(now - t_prev, config.safety.max_step_dt_s)
            assert np.all(np.abs(q - prev) <= allowed + 1e-9)
            prev, t_prev = q, now
    assert loop.stats.limit_violations == 0
    assert sim.violations == {"position": 0, "speed": 0}
