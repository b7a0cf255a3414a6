"""One frame path (palmpick/track.py): replay (pipeline.py) and the live loop (control/loop.py) run the same
stages, so on the same frames they give the same targets, the same IK answers and the same trigger events.

Each real recording runs through the loop on the simulated arm; wherever the loop tracks (after its ramp
to the ready pose, outside holds), replay runs from the frame the loop started tracking, its IK seeded
with the ready pose as the loop's is, and the two are compared frame by frame: the target (eq. 28), the
joints (the IK's four-step choice, eqs. 6-22) and the tap and pick events, exactly. A hold ends the
comparison of its segment: the loop's filter does not take a held frame, replay's does, so from there the
two filters have seen different frames (the next segment starts after the loop's next ramp); a hold right
after the ramp only delays the segment's start, to the loop's first tracked frame.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from palmpick.arm.selection import solve
from palmpick.config import load_config
from palmpick.control.loop import ControlLoop
from palmpick.control.modes import MODES, Mode
from palmpick.control.payloads import to_json
from palmpick.hand.sources.replay import read_recording
from palmpick.hand.steering import steering_hand
from palmpick.mapping import Mapper
from palmpick.pipeline import Pipeline
from palmpick.robots.base import PICK_PHASES, PickPhase
from palmpick.robots.sim.robot import SimRobot
from palmpick.robots.sim.scene import make_scene
from palmpick.signal.splice import splice_double_tap
from tests.hand_fixtures import data_file

ROOT = Path(__file__).parents[1]

RECORDINGS = [
    "leapjs-plugins/decoded/finger-tap-54fps.json",  # spliced: two taps 0.3 s apart, a double tap, a pick
    "leapjs-plugins/decoded/finger-tap-110fps.json",
    "leapjs-playback/decoded/pinch-57fps.json",
    "leapjs-playback/decoded/wave.json",
    "jaanga-gestification/leapmotion-01.json",
]


def _frames(rel: str) -> list:
    frames = list(read_recording(data_file(rel)))
    if "finger-tap" in rel:
        frames, _, _ = splice_double_tap(frames, 0.3)  # its two real taps as a double tap
    return frames


def _run_loop(cfg, frames):
    """The loop on the simulated arm at the frames' clock; per frame: (tracked, target, joints, events),
    and the indices of the frames at which it reached the ready pose and started tracking."""
    ready = solve(cfg.arm, Mapper(cfg.mapping).centre_target(), cfg.arm.zero_pose_deg).joints_deg
    sim = SimRobot(cfg, make_scene(cfg, 0, 0), initial_deg=ready)  # a short ramp: the recordings are short
    loop = ControlLoop(cfg, sim, sim.clock, wait=lambda dt: sim.advance_to(sim.clock.now_s() + dt))
    events: list[tuple[str, dict]] = []
    loop.bus.subscribe(lambda topic, _ts, p: events.append((topic, to_json(p))))
    loop.start()
    loop.set_collaborative(True)
    t0 = frames[0].timestamp_us
    rows, starts = [], []
    for i, f in enumerate(frames):
        t = (f.timestamp_us - t0) / 1e6
        if t > sim.clock.now_s():
            sim.advance_to(t)
        n = len(events)
        loop.on_frame(f)
        new = events[n:]
        if any(topic == "mode" and p.get("tracking") for topic, p in new):
            starts.append(i)
        target = next((p for topic, p in new if topic == "target"), None)
        out = [p for topic, p in new if topic == "tap"]
        out += [p["trigger"] for topic, p in new if topic == "pick" and "trigger" in p]
        joints = None if target is None or not target["reachable"] else loop._last_good.copy()  # noqa: SLF001
        rows.append((target is not None, None if target is None else target["target_m"], joints, out))
    return loop, rows, starts


@pytest.mark.parametrize("rel", RECORDINGS)
def test_replay_and_the_loop_run_the_same_frame_path(rel, record_property):
    cfg = load_config(None)
    frames = _frames(rel)
    loop, rows, starts = _run_loop(cfg, frames)
    assert starts, "the loop never reached the ready pose"
    compared = moved = events_compared = 0
    for k, start in enumerate(starts):
        end = starts[k + 1] if k + 1 < len(starts) else len(frames)
        first = next((i for i in range(start + 1, end) if rows[i][0]), end)
        # a hold right after the ramp (the hand out of the box): the loop's filter has not seen those
        # frames, so replay starts where the loop's filter does
        replay = Pipeline(config=cfg, seed_deg=loop.ready_deg.copy())
        prev_joints = None
        for i in range(first, end):
            tracked, target, joints, events = rows[i]
            if not tracked:
                break  # a hold (or the pick): the two filters have seen different frames from here
            record, replay_events = replay.step(frames[i])
            assert record["target_m"] == target, (rel, i)
            if joints is None:
                assert record["joints_deg"] is None, (rel, i)
            else:
                assert record["joints_deg"] == [float(v) for v in joints], (rel, i)
                if prev_joints is not None and np.max(np.abs(joints - prev_joints)) > 1e-6:
                    moved += 1
                prev_joints = joints
            assert replay_events == events, (rel, i)
            events_compared += len(events)
            compared += 1
    record_property("frames_compared", compared)
    record_property("frames_the_arm_moved", moved)
    record_property("events_compared", events_compared)
    print(f"{rel}: {compared} frames compared, the IK answer moved on {moved}, {events_compared} events")
    # the comparison ran over most of each recording, with the arm moving (not a still hand)
    assert compared >= 30 and moved >= 5, (compared, moved)
    if rel.endswith("finger-tap-54fps.json"):
        kinds = [e["type"] for row in rows for e in row[3]]
        assert kinds.count("tap") == 2 and kinds.count("pick") == 1, kinds  # the events were exercised
        tap = next(e for row in rows for e in row[3] if e["type"] == "tap")
        assert tap["depth_mm"] > 0  # replay's taps carry the depth now, as the loop's always did


def test_the_steering_hand_of_replay_is_the_loops():
    # one rule, one place (hand/steering.py): pipeline.py re-exports it
    from palmpick import pipeline

    assert pipeline.steering_hand is steering_hand


def test_control_imports_no_replay_pipeline():
    code = (
        "import sys, json; import palmpick.control.loop, palmpick.session; "
        "print(json.dumps(sorted(m for m in sys.modules if m in ('palmpick.pipeline', 'palmpick.commands.replay'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []


def test_the_pick_phases_are_the_firmwares():
    # firmware/core/harvest.cpp phase_name(): the names, in the order of the Phase enum
    src = (ROOT / "firmware/core/harvest.cpp").read_text()
    body = src[src.index("const char* phase_name(") :]
    body = body[: body.index("\n}\n")]
    cases = re.findall(r"case Phase::k(\w+):\s*return \"(\w+)\";", body)
    assert [name for _, name in cases] == list(PICK_PHASES) == [p.value for p in PickPhase]
    assert [enum.lower() for enum, _ in cases] == [p.name.lower() for p in PickPhase]


def test_modes_are_their_wire_strings():
    # a Mode is its string: JSON, MCAP and the remote protocol carry it unchanged
    assert json.dumps({"mode": Mode.STOPPED}) == '{"mode": "stopped"}'
    assert MODES == ("zero", "ready", "drop", "stopped", "idle")
