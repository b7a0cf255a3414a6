"""The Communication panel's Connect / Disconnect (paper 2.8.3, Fig. 12) on a live session: switching from
the simulated arm to the lower computer (the firmware emulator on a real pty) and back while the session
runs; the new arm never moves by itself; a connect that cannot succeed changes nothing; a board lost
mid-session is let go and the session goes on; every change is in the recording."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from palmpick.control.modes import StopLatched
from palmpick.control.payloads import JointsState, to_json
from palmpick.errors import PalmpickError
from palmpick.hmi.live import start_live
from palmpick.hmi.server import ServeOptions
from palmpick.record.mcap_reader import read_session
from tests._browser import open_tab
from tests._wait import until as _until
from tests.lower_fixtures import emulator, quick_cfg  # noqa: F401

ZERO = (90.0, 90.0, 0.0, 0.0)  # the zero pose: the arm straight up (2.8.2)


class MotionLines:
    """An EventBus listener counting the host's motion commands ('c' lines, Fig. 11) on the serial link."""

    def __init__(self) -> None:
        self.n = 0

    def __call__(self, topic: str, ts: int, payload: dict) -> None:
        if topic == "serial/tx" and str(payload.get("line", "")).startswith("c "):
            self.n += 1


def _count(live, topic: str) -> int:
    return live.interface.state.view().counts.get(topic, 0)


def _near(q, goal, tol: float = 0.6) -> bool:
    return q is not None and all(abs(a - b) <= tol for a, b in zip(q, goal, strict=True))


def _measured(live):
    st = live.interface.state.view().event("joints/state", JointsState)
    return None if st is None else st.joints_deg


def test_connect_switches_the_simulator_for_the_lower_computer_and_back(
    emulator,  # noqa: F811
    quick_cfg,  # noqa: F811
    tmp_path: Path,
) -> None:
    session = tmp_path / "switch.mcap"
    live = start_live(quick_cfg, "sim", "dragged", ServeOptions(port=0), session, fruits=2)
    control = live.interface.control
    motion = MotionLines()
    live.loop.bus.subscribe(motion)
    try:
        sim = live.robot
        assert live.interface.extras.robot.name == "sim (MuJoCo)" and len(live.interface.fruit_nodes) == 2
        control.set_mode("ready")
        assert _until(lambda: live.loop.tracking)  # the simulated arm follows the hand

        status = live.connect(emulator.port, 1_000_000)
        assert status == f"connected: lower computer on {emulator.port}"
        assert live.robot is not sim and live.loop.robot is live.robot
        # the new arm waits, stopped, for the operator: it never moves by itself
        assert live.loop.modes.mode == "stopped"
        assert to_json(live.loop.latest.get("safety") or {}).get("hold") == "robot_switched"
        before = motion.n
        time.sleep(0.6)
        assert motion.n == before
        # the page shows the new robot: its name, no simulated tree, the port field holds its spec
        assert _until(lambda: live.interface.extras.robot.name == f"lower computer on {emulator.port}")
        assert _until(lambda: not live.interface.fruit_nodes)
        assert live.interface.comm.port_text.value.startswith(f"serial:{emulator.port}")

        # the board stopped at connect (it boots so): no mode request releases it, the operator's Reset does
        assert live.loop.stop_cause == "board stopped at connect"
        with pytest.raises(StopLatched, match="board stopped at connect"):
            control.set_mode("zero")
        control.reset()
        assert live.loop.modes.mode == "idle" and motion.n == before  # the reset moves nothing
        control.set_mode("zero")  # now it moves, ramped from where the board's arm is, to the zero pose
        assert _until(lambda: motion.n > before)
        assert _until(lambda: _near(_measured(live), ZERO), timeout=20.0)
        assert live.loop.stats.limit_violations == 0

        assert live.disconnect() == f"disconnected: lower computer on {emulator.port}"
        assert live.robot is None and live.loop.modes.mode == "stopped"
        with pytest.raises(PalmpickError, match="no robot is connected"):
            control.set_mode("zero")
        control.emergency_stop()  # nothing to stop: accepted, changes nothing
        # the hand is still watched with no robot: the frames go on reaching the page and the recording
        frames = _count(live, "hand/frame")
        assert _until(lambda: _count(live, "hand/frame") > frames + 5)
        assert _until(lambda: live.interface.extras.robot.name.startswith("not connected"))

        # the port was let go: the same board connects again, and then the simulator
        assert live.connect(f"serial:{emulator.port}", 1_000_000).startswith("connected: lower computer")
        assert live.connect("sim", 1_000_000) == "connected: sim (MuJoCo)"
        assert _until(lambda: len(live.interface.fruit_nodes) == 2)
        assert live.loop.stop_cause == "robot connected"
        control.reset()  # a robot just connected waits for the operator's Reset, then a mode
        control.set_mode("zero")
        assert _until(lambda: _near(_measured(live), ZERO, 1.0), timeout=20.0)
        assert live.alive() and live.error is None
    finally:
        live.close(park=False)
    s = read_session(session)
    events = [(e.payload["event"], e.payload["robot"]) for e in s.topic("connection")]
    assert events == [
        ("connected", "sim"),
        ("connected", f"serial:{emulator.port}@1000000"),
        ("disconnected", f"serial:{emulator.port}@1000000"),
        ("connected", f"serial:{emulator.port}@1000000"),
        ("connected", "sim"),
    ]
    # the lower computer's conversation is in the session between its connect and its disconnect
    assert s.topic("serial/tx") and s.topic("serial/rx")


def test_serve_can_start_with_no_robot_and_connect_one_later(
    emulator,  # noqa: F811
    quick_cfg,  # noqa: F811
    tmp_path: Path,
) -> None:
    """`palmpick serve --robot none`: the page and the recording run, nothing moves, mode requests are
    refused; a board connected from the page then drives, ramped from where its arm is."""
    session = tmp_path / "none.mcap"
    live = start_live(quick_cfg, "none", "dragged", ServeOptions(port=0, camera_hz=0), session, fruits=2)
    control = live.interface.control
    try:
        assert live.robot is None and live.loop.modes.mode == "stopped"
        assert live.interface.extras.robot.name == "not connected" and not live.interface.fruit_nodes
        assert live.interface.comm.port_text.value == ""
        assert live.interface.comm.status_md.content == "not connected"
        assert live.interface.camera.note.content == "no robot connected: no camera"
        with pytest.raises(PalmpickError, match="no robot is connected"):
            control.set_mode("ready")
        frames = _count(live, "hand/frame")
        assert _until(lambda: _count(live, "hand/frame") > frames + 5)  # the hand is watched all the same

        assert live.connect(emulator.port, 1_000_000) == f"connected: lower computer on {emulator.port}"
        assert live.loop.modes.mode == "stopped"  # it waits for the operator
        with pytest.raises(StopLatched):
            control.set_mode("zero")
        control.reset()  # the operator's Reset
        control.set_mode("zero")
        # the board's arm may already stand at zero: wait for the board's acknowledgement of a command too,
        # not only for the measured pose (which can be there before the loop's first command)
        assert _until(lambda: _count(live, "joints/ack") > 0 and _near(_measured(live), ZERO), timeout=20.0)
        assert live.loop.stats.limit_violations == 0 and live.alive() and live.error is None
    finally:
        live.close(park=False)
    s = read_session(session)
    assert [(e.payload["event"], e.payload["robot"]) for e in s.topic("connection")] == [
        ("connected", f"serial:{emulator.port}@1000000")
    ]
    assert s.topic("joints/ack")  # the board's acks, tapped when it was connected (Table 4's response)


def test_a_connect_that_cannot_succeed_changes_nothing(quick_cfg, tmp_path: Path) -> None:  # noqa: F811
    live = start_live(quick_cfg, "sim", "dragged", ServeOptions(port=0, camera_hz=0), None, fruits=2)
    control = live.interface.control
    plain = tmp_path / "not-a-port"
    plain.write_text("x")
    master, slave = os.openpty()  # a real tty with nobody on the other end: no board answers
    try:
        sim = live.robot
        control.set_mode("ready")
        assert _until(lambda: live.loop.tracking)
        for text, why in [
            ("/dev/palmpick-no-such-port", "no serial port /dev/palmpick-no-such-port"),
            (str(plain), "is not a serial port"),
            (str(tmp_path), "is not a serial port"),
            ("usb:/dev/ttyUSB0", "unknown robot"),
            ("serial:/dev/ttyUSB0@12345", "baud 12345 is not one of"),
            ("", "no robot given"),
            (os.ttyname(slave), "no answer from"),  # opens, but no board ever says hello
        ]:
            with pytest.raises(PalmpickError, match=why):
                live.connect(text, 1_000_000)
            assert live.robot is sim and live.loop.robot is sim, text
            assert live.loop.modes.mode == "ready", text
        # the simulated arm kept following the hand all along
        assert live.loop.tracking and live.alive()
        assert live.interface.extras.robot.name == "sim (MuJoCo)"
    finally:
        os.close(master)
        os.close(slave)
        live.close(park=False)


def test_no_switch_while_a_pick_runs(quick_cfg) -> None:  # noqa: F811
    live = start_live(quick_cfg, "sim", "dragged", ServeOptions(port=0, camera_hz=0), None, fruits=2)
    control = live.interface.control
    try:
        control.set_mode("ready")
        assert _until(lambda: live.loop.tracking)
        control.set_mode("drop")  # "Fruit dropping": the pick sequence runs
        assert live.loop.modes.mode == "drop"
        with pytest.raises(PalmpickError, match="a pick is running"):
            live.connect("sim")
        with pytest.raises(PalmpickError, match="a pick is running"):
            live.disconnect()
        assert live.loop.modes.mode in ("drop", "ready")  # the pick goes on (or has just ended)
    finally:
        live.close(park=False)


def test_a_board_lost_mid_session_is_let_go_and_the_session_goes_on(
    quick_cfg,  # noqa: F811
    tmp_path: Path,
) -> None:
    from palmpick.robots.lower.emulator import start_emulator

    emu = start_emulator(quick_cfg, link=str(tmp_path / "ttyLost"))
    session = tmp_path / "lost.mcap"
    live = start_live(quick_cfg, f"serial:{emu.port}", "dragged", ServeOptions(port=0), session)
    try:
        assert live.loop.stop_cause == "board stopped at connect"
        live.interface.control.reset()  # the operator's Reset: the board boots stopped
        live.interface.control.set_mode("zero")
        assert _until(lambda: _measured(live) is not None)
        emu.stop()  # the board is unplugged
        assert _until(lambda: live.robot is None, timeout=20.0)
        assert live.alive() and live.error is None  # the session, its page and its recording go on
        assert live.loop.modes.mode == "stopped"
        assert _until(lambda: "lost" in live.interface.extras.robot.name)
        assert live.connect("sim").startswith("connected: sim")  # and another robot can take over
    finally:
        live.close(park=False)
    events = [e.payload for e in read_session(session).topic("connection")]
    assert [(e["event"], e["robot"]) for e in events] == [
        ("connected", f"serial:{emu.port}"),
        ("lost", f"serial:{emu.port}"),
        ("connected", "sim"),
    ]
    assert "did not come back" in events[1]["detail"]  # why, as the link said it


@pytest.mark.browser
def test_the_page_connects_the_board_and_lets_it_go(emulator, quick_cfg) -> None:  # noqa: F811
    """In Debian's chromium: type the board's port, press Connect, choose Zero, see the board's arm in the
    readouts and its lines in the sent/received areas; Disconnect; a port that is not there is refused on
    the page and changes nothing."""
    from tests._browser import ARTIFACTS, in_browser, press
    from tests._browser import text as _text

    live = start_live(quick_cfg, "sim", "dragged", ServeOptions(port=0, camera_hz=0), None, fruits=2)
    try:
        in_browser(_connect_on_the_page, live, emulator.port, ARTIFACTS, _text, press)
    finally:
        live.close(park=False)


def _connect_on_the_page(browser, live, port, artifacts, text, press) -> None:
    artifacts.mkdir(exist_ok=True)
    page = browser.new_page(viewport={"width": 1200, "height": 1000})
    page.goto(live.interface.url)
    page.get_by_role("button", name="EMERGENCY STOP").wait_for(timeout=30_000)
    assert _until(lambda: "Mode:" in text(page), 30)  # the page is up and shows the mode
    open_tab(page, "Communication")
    # viser's text inputs carry no accessible name: the input that follows the "Port" label
    field = (
        page.locator("label", has_text="Port")
        .filter(has_not_text="Baud")
        .first.locator("xpath=following::input[1]")
    )
    field.wait_for(timeout=30_000)
    assert field.input_value() == "sim"

    # a port that is not there: refused on the page, the simulator still drives
    field.fill("/dev/palmpick-no-such-port")
    field.press("Enter")
    assert _until(lambda: live.interface.comm.port_text.value == "/dev/palmpick-no-such-port")
    press(page.get_by_role("button", name="Connect", exact=True))
    assert _until(lambda: "not changed: no serial port /dev/palmpick-no-such-port" in text(page)), text(page)
    assert live.robot.capabilities.name == "sim (MuJoCo)"

    field.fill(port)
    field.press("Enter")
    assert _until(lambda: live.interface.comm.port_text.value == port)
    press(page.get_by_role("button", name="Connect", exact=True))
    assert _until(lambda: f"connected: lower computer on {port}" in text(page), 30), text(page)
    assert live.robot.capabilities.name == f"lower computer on {port}"
    assert _until(lambda: "Mode: stopped" in text(page))  # the board's arm waits for the operator
    assert _until(lambda: "STOPPED (latched): board stopped at connect" in text(page)), text(page)
    press(page.get_by_role("button", name="Reset stop"))  # the operator's Reset, confirmed
    press(page.get_by_role("button", name="Confirm reset"))
    assert _until(lambda: live.loop.modes.mode == "idle")
    open_tab(page, "Operate")  # the tab with the modes and the joint angles
    press(page.get_by_role("button", name="Zero"))
    assert _until(lambda: _near(_measured(live), ZERO), 30)
    assert _until(lambda: "Measured: θ1 90.00°, θ2 90.00°" in text(page), 20), text(page)
    open_tab(page, "Data sent / received")
    assert _until(lambda: "c " in text(page) and "A " in text(page)), text(page)
    page.screenshot(path=str(artifacts / "hmi-connected-board.png"))

    open_tab(page, "Communication")
    assert live.interface.arm.shown  # the board's arm is drawn while it is connected
    press(page.get_by_role("button", name="Disconnect"))
    assert _until(lambda: f"disconnected: lower computer on {port}" in text(page), 20), text(page)
    assert live.robot is None
    # the status bar says so at once, no mode of the old robot left over, and the arm is no longer drawn
    assert _until(lambda: "Robot: NOT CONNECTED (disconnected)" in text(page), 20), text(page)
    assert "Mode: stopped · collaborative off" in text(page)
    assert "the arm is not drawn" in text(page)
    gone = live.interface.arm_gone_label  # and the 3D view's own label (drawn in the canvas, not the DOM)
    assert gone.visible and gone.text.endswith("no arm drawn"), (gone.visible, gone.text)
    assert not live.interface.arm.shown and not any(n.visible for n in live.interface.arm.nodes)
    assert not live.interface.ghost.shown
    page.screenshot(path=str(artifacts / "hmi-disconnected.png"))
    page.close()


def test_a_direct_dynamixel_bus_connects_moves_and_refuses_to_pick(quick_cfg) -> None:  # noqa: F811
    """A U2D2 straight on the servos (the emulated bus, Protocol 1.0 bytes on a pty): motion only."""
    from palmpick.robots.lower.emulator import start_emulator

    live = start_live(quick_cfg, "sim", "dragged", ServeOptions(port=0, camera_hz=0), None, fruits=1)
    try:
        with start_emulator(quick_cfg, servos_only=True) as emu:
            status = live.connect(f"dynamixel:{emu.port}", quick_cfg.bus.baud)
            assert status == f"connected: Dynamixel bus on {emu.port}"
            assert live.interface.control is not None and live.loop.modes.mode == "stopped"
            live.interface.control.reset()  # the operator's Reset of a robot just connected
            live.interface.control.set_mode("ready")
            ready = tuple(float(x) for x in live.loop.ready_deg)
            assert _until(lambda: _near(_measured(live), ready, 1.0), timeout=30.0)
            assert _until(lambda: live.loop.tracking)
            with pytest.raises(ValueError, match="pick refused"):
                live.interface.control.set_mode("drop")  # no knife nor gripper on this bus
            assert live.disconnect().startswith("disconnected: Dynamixel bus")
        assert live.alive() and live.error is None
    finally:
        live.close(park=False)
