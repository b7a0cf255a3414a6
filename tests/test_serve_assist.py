"""The picking assist in `palmpick serve`'s live session (live_fruit.py LiveFruit, hmi/live.py) without a page:
with the assist off its perception never runs, whatever the hand does; set to snap it tracks the simulated
tree's fruit through the simulator's rendered tree camera (the tracks lie on the scene's fruit, which only
checks them) and stops again once set back to off; a robot with no RGB-D camera (the lower computer on
the firmware emulator's pty) says in the page and the log why the assist has no fruit; in auto, the fruit
the hand heads for, confirmed with the double tap, is approached (the gripper camera's close-ups) and picked
into the basket. The interactive
`palmpick demo`, its mission started with the assist off, gets the same live assist from its page. Every wait is for a
state of the loop or the assist, never a sleep; the frames counted are the loop's own "target" events."""

from __future__ import annotations

import argparse
import logging
import math
import threading

import numpy as np

from palmpick.config import load_config
from palmpick.hmi.live import start_live
from palmpick.hmi.robot_view import NO_FRUIT_SOURCE
from palmpick.hmi.server import ServeOptions
from palmpick.mission.inverse_mapping import palm_for_target
from tests._wait import until
from tests.lower_fixtures import emulator, quick_cfg  # noqa: F401
from tests.test_browser_assist_live import END_M, START_M, AssistEvents, _reach, farthest_tracked

FRAMES = 60  # the loop's frames watched for a look that must not come (~1 s of the dragged hand's 60 Hz)
ON_FRUIT_M = 0.03  # a track lies this near a fruit of the scene


class Frames:
    """The loop's frames that reached the IK ("target" events), counted on its bus."""

    def __init__(self, bus) -> None:
        self.n = 0
        self._lock = threading.Lock()
        bus.subscribe(self._on)

    def _on(self, topic: str, _ts: int, _payload: object) -> None:
        if topic == "target":
            with self._lock:
                self.n += 1

    def more(self, k: int) -> bool:
        start = self.n
        return bool(until(lambda: self.n >= start + k, 30))


def _sway(live, cfg, frames: Frames) -> None:
    """The dragged hand moves about (the assist would have something to mean) for FRAMES frames."""
    hand = live.interface.extras.dragged_hand
    for i, target in enumerate(np.linspace([-0.05, 0.28, 0.05], [0.08, 0.33, 0.1], 6)):
        hand.set_palm(tuple(palm_for_target(target, cfg.mapping)))
        assert frames.more(FRAMES // 6), f"the loop ran no frames ({i})"


def test_off_runs_nothing_snap_tracks_the_tree_and_off_again_stops(quick_cfg) -> None:  # noqa: F811
    cfg = quick_cfg
    # no page camera (camera_hz 0): every render counted is the assist's
    live = start_live(cfg, "sim", "dragged", ServeOptions(port=0, camera_hz=0.0), None, fruits=3)
    frames = Frames(live.loop.bus)
    fruit, feed = live.fruit, live._feed  # noqa: SLF001
    try:
        assert fruit is not None and feed is not None and fruit.has_cameras
        live.interface.control.set_mode("ready")
        assert until(lambda: live.loop.tracking, 60)
        assert live.loop.assist_mode == "off"
        _sway(live, cfg, frames)
        assert fruit.idle and fruit.looks == 0 and feed.renders == 0, (fruit.looks, feed.renders)

        live.interface.control.set_setting("assist", "snap")
        tracks = until(lambda: fruit.tracked(), 60)
        assert tracks, f"snap: no fruit tracked after {fruit.looks} looks"
        truth = live.robot.fruit_positions()
        for t in tracks:
            off = min(float(np.linalg.norm(t.position_m - p)) for p in truth)
            assert off < ON_FRUIT_M, (t, truth)
        looked, rendered = fruit.looks, feed.renders
        print(f"snap: {len(tracks)} of {len(truth)} fruit tracked, {looked} looks, {rendered} renders")
        assert looked >= 3 and rendered >= 1  # three looks confirm a track (perception/tracker.py)

        live.interface.control.set_setting("assist", "off")
        assert until(lambda: fruit.idle, 20), "the assist's perception still runs with the mode off"
        looked, rendered = fruit.looks, feed.renders
        _sway(live, cfg, frames)
        assert (fruit.looks, feed.renders) == (looked, rendered)
        assert fruit.idle
    finally:
        live.close(park=False)
    assert live.error is None


def test_a_robot_without_a_camera_says_why_the_assist_has_no_fruit(emulator, quick_cfg, caplog) -> None:  # noqa: F811
    live = start_live(quick_cfg, "sim", "dragged", ServeOptions(port=0, camera_hz=0.0), None, fruits=2)
    ui = live.interface
    try:
        assert live.fruit is not None and live.fruit.has_cameras
        assert live.connect(emulator.port, 1_000_000).startswith("connected: lower computer")
        assert not live.fruit.has_cameras and live.fruit.note == NO_FRUIT_SOURCE
        assert until(lambda: ui.extras.robot.name.startswith("lower computer"), 20)
        assert ui.extras.robot.no_fruit_source == NO_FRUIT_SOURCE
        with caplog.at_level(logging.WARNING, logger="palmpick.session"):
            ui.control.set_setting("assist", "snap")
            assert until(lambda: NO_FRUIT_SOURCE in caplog.text, 10), caplog.text
        line = f"**Assist**: snap, level 0.50: {NO_FRUIT_SOURCE}"
        assert until(lambda: ui.assist.phase_md.content == line, 20), ui.assist.phase_md.content
        assert until(lambda: line in ui.status_md.content, 20), ui.status_md.content
        # back on the simulator the assist has its cameras again, and the page no note
        assert live.connect("sim").startswith("connected: sim")
        assert live.fruit.has_cameras and live.fruit.note != NO_FRUIT_SOURCE
        plain = "**Assist**: snap, level 0.50: no fruit meant"
        assert until(lambda: ui.assist.phase_md.content == plain, 20), ui.assist.phase_md.content
    finally:
        live.close(park=False)
    assert live.error is None


def test_the_demo_page_turns_the_real_assist_on_for_a_mission_started_off() -> None:
    from palmpick.assist import PickAssist
    from palmpick.commands import demo
    from palmpick.live_fruit import LiveFruit
    from palmpick.mission.harvest import Mission

    cfg = load_config()
    lock = threading.RLock()
    # the interactive demo: the wall clock's pace, the human-like operator, the assist off at the start
    mission = Mission(cfg, 1, 4, realtime=True, lock=lock, operator="human", assist="off")
    ui = demo._open_interface(argparse.Namespace(port=0, json=True), cfg, mission, lock)  # noqa: SLF001
    assert ui is not None
    # the page's camera as an open page shows it: its renderer (the assist's too) up before the mission
    assert until(lambda: ui.extras.robot.camera() is not None, 60), "the interface's camera never started"
    try:
        assist = mission.loop.assist
        assert isinstance(assist, PickAssist) and isinstance(assist.source, LiveFruit)
        fruit = assist.source
        assert fruit.has_cameras and fruit.idle and fruit.looks == 0
        ui.control.set_setting("assist", "snap")  # the page's Settings -> Assist
        report = mission.run()
    finally:
        ui.close()
    fruit.close()
    truth = np.asarray(mission.scene.fruits[0].position_m)
    on = [fid for _, fid, p in assist.highlighted if np.linalg.norm(p - truth) < ON_FRUIT_M]
    print(
        f"demo: {fruit.looks} looks, highlighted {[(i, np.round(p, 3).tolist()) for _, i, p in assist.highlighted]}"
        f", fruit at {np.round(truth, 3).tolist()}"
    )
    assert fruit.looks >= 3 and on, (fruit.looks, assist.highlighted)
    assert report.assist == "snap"  # the loop's mode as the mission started: the page's
    assert report.per_fruit[0].in_basket and report.violations["commands"] == 0


def test_auto_picks_the_fruit_the_hand_heads_for_once_the_double_tap_confirms_it() -> None:
    from palmpick.control.payloads import PickFinished

    cfg = load_config()
    live = start_live(cfg, "sim", "dragged", ServeOptions(port=0, camera_hz=0.0), None, fruits=3)
    events = AssistEvents(live.loop.bus)
    picks: list[PickFinished] = []
    live.loop.bus.subscribe(lambda topic, _ts, p: picks.append(p) if isinstance(p, PickFinished) else None)
    hand = live.interface.extras.dragged_hand
    try:
        live.interface.control.set_mode("ready")
        assert until(lambda: live.loop.tracking, 60)
        live.interface.control.set_setting("assist", "auto")
        tracks = until(lambda: live.fruit.tracked(), 60)
        assert tracks, "auto: no fruit tracked"
        _, fruit_m = farthest_tracked(live, tracks)  # as the browser test goes for it
        k = int(np.argmin(np.linalg.norm(live.robot.fruit_positions() - fruit_m, axis=1)))
        r = math.hypot(fruit_m[0], fruit_m[1])
        u = np.array([fruit_m[0], fruit_m[1], 0.0]) / r
        start = fruit_m - min(START_M, r - cfg.mapping.r_near_m - 0.01) * u
        hand.set_palm(tuple(palm_for_target(start, cfg.mapping)))
        assert until(lambda: np.linalg.norm(live.loop.latest["target"].target_m - start) < 0.03, 20)
        n = len(events.states)
        _reach(live, cfg, start, fruit_m - END_M * u)
        meant = until(lambda: events.first(n, "intent"), 20)
        assert meant is not None and meant.fruit_m is not None, events.since(n)
        assert np.linalg.norm(np.subtract(meant.fruit_m, fruit_m)) < ON_FRUIT_M, (meant, fruit_m)
        assert hand.double_tap()
        confirmed = until(lambda: events.first(n, "confirmed"), 20)
        assert confirmed is not None and confirmed.fruit == meant.fruit, events.since(n)
        done = until(lambda: next((p for p in picks if p.result == "done"), None), 60)
        assert done is not None and done.fruit_held, picks
        assert until(lambda: live.robot.in_basket()[k], 30), live.robot.fruit_positions()[k]
        print(f"auto: fruit {meant.fruit} picked, {live.fruit.close_ups} close-ups, {live.fruit.looks} looks")
        assert live.fruit.close_ups >= 1  # the gripper camera's servo in the last centimetres
        assert live.loop.stats.limit_violations == 0
    finally:
        live.close(park=False)
    assert live.error is None
