"""Nothing is imported while hand frames flow.

A module imported on the frame path costs its import the first time the path reaches it: numpy's masked
arrays took ~0.1 s on the first tap of a session (np.median), inside the operator's 100 ms silence budget,
and the robot held on every run. The check is on what gets imported, not on a time: each path runs in a
fresh interpreter, is built, and then its frames (with taps, a double tap and a pick in them) must leave
sys.modules as it was.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

from tests.hand_fixtures import data_file

TAPS = "leapjs-plugins/decoded/finger-tap-54fps.json"

OPERATOR = """
    import sys, json
    from palmpick.config import load_config
    from palmpick.hand.sources.replay import read_recording
    from palmpick.hand.steering import steering_hand
    from palmpick.remote.messages import Sender, encode, hand_body
    from palmpick.remote.remote_trigger import pick_event
    from palmpick.signal.chain import FilterChain
    from palmpick.signal.trigger import PickTrigger

    cfg = load_config(None)
    from palmpick.signal.splice import splice_double_tap
    frames, _, _ = splice_double_tap(list(read_recording(PATH)), 0.3)  # its two real taps 0.3 s apart
    chain, trigger, sender = FilterChain(cfg.filter), PickTrigger(cfg.trigger), Sender("op")
    before = set(sys.modules)
    taps = picks = 0
    for f in frames:  # what OperatorStation.feed does with each frame, less the zenoh put
        hand, _ = steering_hand(f, "right")
        palm = None if hand is None else chain.update(f.timestamp_us, hand.palm_position)
        encode(sender.envelope("hand", hand_body(f, hand, palm)))
        if hand is not None:
            t, pick = trigger.update(f)
            taps += len(t)
            for tap in t:
                sender.encode("event", {"type": "tap"} | tap.as_event())
            if pick is not None:
                sender.encode("event", pick_event(pick))
                picks += 1
    print(json.dumps({"new": sorted(set(sys.modules) - before), "taps": taps, "picks": picks}))
"""

ROBOT = """
    import sys, json
    from palmpick.arm.selection import solve
    from palmpick.config import load_config
    from palmpick.control.loop import ControlLoop
    from palmpick.hand.sources.replay import read_recording
    from palmpick.mapping import Mapper
    from palmpick.robots.sim.robot import SimRobot
    from palmpick.robots.sim.scene import make_scene

    cfg = load_config(None)
    from palmpick.signal.splice import splice_double_tap
    frames, _, _ = splice_double_tap(list(read_recording(PATH)), 0.3)  # its two real taps 0.3 s apart
    ready = solve(cfg.arm, Mapper(cfg.mapping).centre_target(), cfg.arm.zero_pose_deg).joints_deg
    sim = SimRobot(cfg, make_scene(cfg, 0, 0), initial_deg=ready)
    loop = ControlLoop(cfg, sim, sim.clock, wait=lambda dt: sim.advance_to(sim.clock.now_s() + dt))
    picks = []
    loop.bus.subscribe(lambda topic, ts, p: picks.append(p) if topic == "pick" else None)
    loop.start()
    loop.set_collaborative(True)
    before = set(sys.modules)
    t0 = frames[0].timestamp_us
    for f in frames:  # the robot station's and the interface's per-frame work, on the simulated arm
        t = (f.timestamp_us - t0) / 1e6
        if t > sim.clock.now_s():
            sim.advance_to(t)
        loop.on_frame(f)
    print(json.dumps({"new": sorted(set(sys.modules) - before), "picks": len(picks)}))
"""


def _run(script: str) -> dict:
    code = f"PATH = {str(data_file(TAPS))!r}\n" + textwrap.dedent(script)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_the_operators_frame_path_imports_nothing():
    r = _run(OPERATOR)
    assert r["taps"] >= 2 and r["picks"] == 1, r  # the path that imported numpy.ma was exercised
    assert r["new"] == [], r


def test_the_robots_frame_path_imports_nothing():
    r = _run(ROBOT)
    assert r["picks"] >= 1, r  # a pick ran: the cut, twist and drop phases are on the path too
    assert r["new"] == [], r
