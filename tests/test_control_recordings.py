"""Real Leap recordings (../shared/data/leap) steering the simulated arm through the whole loop: whatever the
hands in them do (taps, flapping, low confidence, leaving the view), no command leaves the limits or the
speed bound, and the arm does follow the hand where the hand is usable."""

from __future__ import annotations

import dataclasses
from collections import Counter

import numpy as np
import pytest

from palmpick.control.loop import ControlLoop
from palmpick.control.payloads import Hold
from palmpick.hand.sources.replay import read_recording
from palmpick.robots.sim.robot import SimRobot
from palmpick.robots.sim.scene import make_scene
from tests.hand_fixtures import data_file

RECORDINGS = [
    "leapjs-plugins/raw/finger-tap-110fps.json.lz",
    "leapjs-playback/raw/confidence-demo.json.lz",
    "leapjs-playback/raw/flapping.json.lz",
]


def run(config, rel: str, max_frames: int = 1500):
    path = data_file(rel)  # the shared data lives outside the repository
    from palmpick.arm.selection import solve
    from palmpick.mapping import Mapper

    # the arm starts at the ready pose, so even a short recording steers it
    ready = solve(config.arm, Mapper(config.mapping).centre_target(), config.arm.zero_pose_deg).joints_deg
    sim = SimRobot(config, make_scene(config, 0, 0), initial_deg=ready)
    loop = ControlLoop(config, sim, sim.clock, wait=lambda dt: sim.advance_to(sim.clock.now_s() + dt))
    holds = Counter()
    loop.bus.subscribe(lambda topic, ts, p: holds.update([p.hold]) if isinstance(p, Hold) else None)
    loop.start()
    loop.set_collaborative(True)
    t0 = None
    for i, frame in enumerate(read_recording(path)):
        if i >= max_frames:
            break
        if t0 is None:
            t0 = frame.timestamp_us - int(sim.clock.now_s() * 1e6)
        t = (frame.timestamp_us - t0) / 1e6
        if t > sim.clock.now_s():
            sim.advance_to(t)
        loop.on_frame(frame)
    return sim, loop, holds


@pytest.mark.parametrize("rel", RECORDINGS)
def test_recordings_never_break_limits_or_speed(config, rel):
    sim, loop, holds = run(config, rel)
    assert loop.stats.frames > 100
    assert loop.stats.limit_violations == 0 and loop.stats.max_step_ratio <= 1.0 + 1e-9
    assert sim.violations == {"position": 0, "speed": 0}
    assert loop.tracking  # it reached the ready pose and followed the recorded hand


def test_low_confidence_frames_hold_the_arm(config):
    # confidence-demo's hand drops to 0.26; with a stricter threshold those frames must hold the arm
    strict = dataclasses.replace(config, safety=dataclasses.replace(config.safety, min_confidence=0.5))
    path = data_file("leapjs-playback/raw/confidence-demo.json.lz")
    frames = list(read_recording(path))
    unsure = sum(1 for f in frames for h in f.hands if h.confidence is not None and h.confidence < 0.5)
    assert unsure > 0
    _, loop, holds = run(strict, "leapjs-playback/raw/confidence-demo.json.lz", max_frames=6000)
    assert holds["low_confidence"] > 0
    assert loop.stats.limit_violations == 0


def test_the_arm_follows_a_recorded_hand(config):
    sim, loop, _ = run(config, "leapjs-playback/raw/flapping.json.lz")
    q = np.array(sim.joints_deg())
    assert np.max(np.abs(q - loop.ready_deg)) > 2.0  # it moved away from the ready pose with the hand
