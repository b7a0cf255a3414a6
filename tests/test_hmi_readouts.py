"""What the page shows, without a browser: the paper's monitoring areas from real payloads, the
self-check window's verdicts, the dragged hand (through palmpick's own tap detector), the 3D geometry."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from palmpick.arm.kinematics import fk, frame_origins
from palmpick.control.payloads import (
    JointsAck,
    JointsCommand,
    JointsState,
    ModeChange,
    SettingChanged,
    StateReport,
    Target,
)
from palmpick.hand.sources.replay import read_recording
from palmpick.hmi import readouts, scene3d
from palmpick.hmi.drag_hand import BOX, DraggedHand, DraggedHandError
from palmpick.hmi.selfcheck import self_check
from palmpick.hmi.state import InterfaceState
from palmpick.record.leap_json import frame_to_leap_json
from palmpick.signal.taps import TapDetector
from tests.hand_fixtures import data_file


def test_hand_monitor_from_a_real_v6_frame(config) -> None:
    frames = list(read_recording(data_file("leapjs-plugins/decoded/finger-tap-110fps.json")))
    # a frame whose palm moves (the recording's first ones stand still), so the velocity readout is seen
    frame = next(
        f
        for f in frames
        if f.hands and f.hands[0].fingers and max(abs(c) for c in f.hands[0].palm_velocity or (0,)) > 5
    )
    hand = frame.hands[0]
    shown = readouts.hand_from_leap_frame(frame_to_leap_json(frame), "right")
    text = readouts.hand_monitor(shown, "tap (index)")
    x, y, z = hand.palm_position
    assert f"**Palm centre** (mm): ({x:.1f}, {y:.1f}, {z:.1f})" in text
    assert f"**Hand**: {hand.side}" in text
    # the palm's velocity as the Leap measured it (palmVelocity, mm/s), and its magnitude
    v = hand.palm_velocity
    speed = (v[0] ** 2 + v[1] ** 2 + v[2] ** 2) ** 0.5
    assert f"**Palm velocity**: {speed:.0f} mm/s ({v[0]:.0f}, {v[1]:.0f}, {v[2]:.0f})" in text
    ext = sum(1 for f in hand.fingers if f.extended in (True, None))
    assert f"**Fingers**: {ext} extended of {len(hand.fingers)}" in text
    assert "**Gesture**: tap (index)" in text
    index = next(f for f in hand.fingers if f.type == 1)
    assert (
        f"- index: ({index.tip_position[0]:.1f}, {index.tip_position[1]:.1f}, {index.tip_position[2]:.1f})"
        in text
    )
    ny = hand.palm_normal[1]
    assert ("palm down" if ny < -0.7 else "palm up" if ny > 0.7 else "palm sideways") in text


def test_hand_monitor_says_when_no_hand() -> None:
    assert readouts.hand_monitor(None) == "**Hand**: none in view"
    assert readouts.hand_from_leap_frame({"id": 1, "timestamp": 5, "hands": [], "pointables": []}) is None
    # two hands: the steering side is chosen
    frame = {
        "hands": [
            {"id": 1, "type": "left", "palmPosition": [-50, 200, 0]},
            {"id": 2, "type": "right", "palmPosition": [60, 210, 5]},
        ],
        "pointables": [{"id": 21, "handId": 2, "type": 1, "tipPosition": [60, 190, -80], "extended": True}],
    }
    right = readouts.hand_from_leap_frame(frame, "right")
    assert right["palm"] == [60, 210, 5] and len(right["fingers"]) == 1
    assert readouts.hand_from_leap_frame(frame, "left")["palm"] == [-50, 200, 0]


def test_arm_monitor_and_serial_areas() -> None:
    text = readouts.arm_monitor(
        JointsCommand((90, 60, -60, 0), 60.0, False, None),
        StateReport((89.5, 61.25, -59.0, 0.0), "cutting", 2, None, False),
        Target((0.0, 0.34, 0.09), (False, False, False), False, "theta3_range"),
    )
    assert "**Measured**: θ1   89.50°, θ2   61.25°, θ3  -59.00°, θ4    0.00°" in text
    assert "**Target** (m): (0.000, 0.340, 0.090) — unreachable" in text and "**Hold**: theta3_range" in text
    assert "**Pick phase**: cutting" in text and "**Picks done**: 2" in text
    log = readouts.serial_log([(1_500_000, "c90.0,60.0,-60.0,0.0"), (1_540_000, "ok")])
    assert log == "```\n     1.500  c90.0,60.0,-60.0,0.0\n     1.540  ok\n```"
    assert readouts.serial_line({"line": "d\r\n"}) == "d"


def test_state_keeps_mode_apart_from_settings_and_counts_the_hand_rate() -> None:
    now = [100.0]
    st = InterfaceState(log_lines=3, clock=lambda: now[0])
    st("mode", 0, ModeChange("ready", True))
    st("mode", 0, SettingChanged("moving_speed_deg_s", 30.0))  # control/loop.py reports settings on "mode"
    for i in range(5):
        st("serial/tx", i, {"line": f"c{i}"})
    for i in range(30):
        now[0] = 100.0 + i / 30
        st("hand/raw", i, {"palm": [0, 200, 0]})
    v = st.view()
    assert v.payload("mode") == ModeChange("ready", True)
    assert v.event("mode/setting", SettingChanged).value == 30.0
    assert [line for _, line in v.tx] == ["c2", "c3", "c4"]
    assert v.hand_rate_hz == 30.0


def test_self_check_judges_each_unit(config) -> None:
    now = [0.0]
    st = InterfaceState(clock=lambda: now[0])
    items = {i.name: i for i in self_check(st.view(), config.arm, 0.0)}
    assert not any(i.ok for i in items.values())  # nothing heard yet: every unit fails, and says why
    assert items["communication"].detail == "no reply from the robot yet"
    for k in range(40):
        now[0] = k / 40
        st("hand/raw", k, {"palm": [0, 200, 0]})
    st("joints/command", 1, JointsCommand((90, 60, -60, 0), 60.0, False, None))
    st("joints/state", 2, JointsState((90, 60.5, -60, 0), "idle"))
    st("joints/ack", 2, JointsAck(1, 74.4, (90, 60.5, -60, 0), (0,)))  # the robot's response
    items = {i.name: i for i in self_check(st.view(), config.arm, 1.0)}
    assert all(i.ok for i in items.values()), items
    assert "response 74.4 ms" in items["communication"].detail
    # a joint beyond its limit and an arm that does not follow its command fail their checks
    st("joints/state", 3, JointsState((90, 60, -160, 0), "idle"))
    items = {i.name: i for i in self_check(st.view(), config.arm, 3.0)}
    assert not items["operating range"].ok and not items["manipulator motion"].ok
    assert not items["Leap data"].ok  # and the hand went quiet 2 s ago


def test_dragged_hand_is_clamped_and_refuses_nan() -> None:
    hand = DraggedHand()
    assert hand.set_palm((500.0, 200.0, -10.0)) == (BOX.center[0] + BOX.size[0] / 2, 200.0, -10.0)
    with pytest.raises(DraggedHandError):
        hand.set_palm((float("nan"), 200.0, 0.0))
    assert hand.palm == (BOX.center[0] + BOX.size[0] / 2, 200.0, -10.0)  # unchanged by the bad input
    hand.set_present(False)
    assert hand.frame_at(1.0).hands == ()


@pytest.mark.parametrize("rate", [30.0, 60.0, 110.0])
def test_dragged_double_tap_is_one_double_tap_for_the_real_detector(rate: float) -> None:
    now = [0.0]
    hand = DraggedHand(rate_hz=rate, clock=lambda: now[0])
    det = TapDetector()
    taps, doubles = [], []
    for i in range(int(3 * rate)):
        now[0] = i / rate
        if i == int(rate):
            assert hand.double_tap() and not hand.double_tap()  # a second press during the tap is refused
        if i == int(2.2 * rate):
            hand.set_palm((30.0, 220.0, 10.0))  # moving the hand later is no tap
        t, d = det.update(hand.frame_at(now[0]))
        taps += t
        doubles += d
    assert len(taps) == 2 and len(doubles) == 1
    assert doubles[0].fingers == {"index"}


def test_arm_drawing_follows_eq1(config) -> None:
    q = [60.0, 40.0, -70.0, 30.0]
    pts = frame_origins(config.arm, q)
    assert pts.shape == (5, 3)
    np.testing.assert_allclose(pts[-1], fk(config.arm, q), atol=1e-12)
    np.testing.assert_allclose(pts[1], [0, 0, config.arm.d1], atol=1e-12)
    lengths = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    np.testing.assert_allclose(
        lengths, [config.arm.d1, config.arm.a1, config.arm.a2, config.arm.a3], atol=1e-12
    )
    # the sector ring's corners sit at the working region's radii and heights (Fig. 10)
    segs = scene3d.sector_segments()
    r = np.hypot(segs[..., 0], segs[..., 1])
    assert r.min() == pytest.approx(0.24) and r.max() == pytest.approx(0.44)
    assert segs[..., 2].min() == pytest.approx(-0.09) and segs[..., 2].max() == pytest.approx(0.27)
    th = np.degrees(np.arctan2(segs[..., 1], segs[..., 0]))
    assert th.min() == pytest.approx(30.0) and th.max() == pytest.approx(150.0)
    p = (12.5, 230.0, -40.0)
    assert scene3d.scene_to_leap(scene3d.leap_to_scene(p)) == pytest.approx(p)
    assert not math.isclose(scene3d.leap_to_scene(p)[1], scene3d.leap_to_scene((12.5, 230.0, 40.0))[1])


def test_sim_camera_renders_the_scene(config) -> None:
    import threading

    from palmpick.hmi.robot_view import sim_camera
    from palmpick.robots.sim.robot import SimRobot
    from palmpick.robots.sim.scene import make_scene

    sim = SimRobot(config, make_scene(config, 3, 1))
    out: dict = {}

    def in_thread() -> None:  # polled as the page's refresher does, until the render process is up
        render, close = sim_camera(sim, threading.RLock())
        end = time.monotonic() + 60
        while (img := render()) is None and time.monotonic() < end:
            time.sleep(0.1)
        out["img"] = img
        close()

    t = threading.Thread(target=in_thread)
    t.start()
    t.join(60)
    img = out["img"]
    assert img is not None and img.shape == (240, 320, 3) and img.dtype == np.uint8
    assert img.std() > 5.0  # a picture, not a blank


def test_dragged_hand_stream_keeps_its_pace_through_a_stall() -> None:
    """A consumer that stalls 0.2 s gets the frames it missed, sampled at their own instants, so a double
    tap during the stall is still one double tap."""
    now = [0.0]
    hand = DraggedHand(rate_hz=60, clock=lambda: now[0], sleep=lambda dt: now.__setitem__(0, now[0] + dt))
    det = TapDetector()
    stamps, doubles = [], []
    for i, frame in enumerate(hand):
        stamps.append(frame.timestamp_us)
        if i == 60:
            hand.double_tap()
            now[0] += 0.2  # the consumer stalls in the middle of the first dip
        doubles += det.update(frame)[1]
        if i == 200:
            break
    steps = {round(b - a, -2) for a, b in zip(stamps, stamps[1:], strict=False)}
    assert steps == {16700.0}  # every frame 1/60 s after the last, stall or not
    assert len(doubles) == 1
