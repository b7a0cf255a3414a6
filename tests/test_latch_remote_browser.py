"""The operator's page (hmi/ on RemoteControl, real Zenoh over loopback, Debian's chromium at 1280x720) and
a robot station on the MuJoCo arm: the page's E-STOP latches the remote robot, the page shows the cause,
"Picking ready" is refused, and the page's confirmed Reset releases it without moving the arm."""

from __future__ import annotations

import numpy as np
import pytest

from palmpick.remote.operator_station import OperatorStation
from palmpick.remote.zsession import ZenohOptions
from tests._browser import in_browser, press
from tests._browser import text as _text
from tests._browser import until as _until
from tests._remote_helpers import free_port, wait_for
from tests.conftest import need_extra

pytestmark = pytest.mark.browser
need_extra("zenoh")  # tests/conftest.py's one rule: skipped locally, failed under CI=true
need_extra("mujoco")


def test_the_operator_page_resets_a_remote_stop_in_two_steps(config):
    from palmpick.hmi.server import OperatorInterface, ServeOptions
    from palmpick.remote.operator_page import RobotSwitch, operator_extras
    from palmpick.remote.robot_station import RobotStation, station_loop
    from palmpick.robots.sim.robot import SimRobot
    from palmpick.robots.sim.scene import make_scene

    port = free_port()
    robot = SimRobot(config, make_scene(config, 1, 1))
    st = RobotStation("r1", station_loop(config, robot), ZenohOptions(listen=(f"tcp/127.0.0.1:{port}",)))
    st.start()
    op = OperatorStation("op-a", "r1", ZenohOptions(connect=(f"tcp/127.0.0.1:{port}",)), config)
    ui = None
    try:
        op.open()
        op.wait_for_robot(10.0)
        op.acquire()
        switch = RobotSwitch(op)
        ui = OperatorInterface(
            op.control, op.bus, config, ServeOptions(port=0, camera_hz=0), operator_extras(switch, "none")
        )
        switch.interface = ui
        in_browser(_scenario, ui.url, st, robot)
    finally:
        if ui is not None:
            ui.close()
        op.close()
        st.close()


def _scenario(browser, url, st, robot) -> None:
    page = browser.new_page(viewport={"width": 1280, "height": 720})
    page.goto(url)
    page.get_by_role("button", name="EMERGENCY STOP").wait_for(timeout=30_000)
    press(page.get_by_role("button", name="EMERGENCY STOP"))
    assert _until(lambda: "STOPPED (latched): remote e-stop by op-a" in _text(page), 20), _text(page)
    assert st.loop.modes.mode == "stopped"
    press(page.get_by_role("button", name="Picking ready"))
    assert _until(lambda: "refused: mode Picking ready" in _text(page)), _text(page)
    assert "the stop is latched (remote e-stop by op-a)" in _text(page)
    assert st.loop.modes.mode == "stopped"
    start = st.loop.stats.frames
    assert wait_for(lambda: st.loop.stats.frames >= start + 20, 10.0)  # the station's idle frames run
    before = np.array(robot.joints_deg())
    press(page.get_by_role("button", name="Reset stop"))
    assert st.loop.modes.mode == "stopped"  # the first click only asks for the confirmation
    press(page.get_by_role("button", name="Confirm reset"))
    assert _until(lambda: st.loop.modes.mode == "idle"), st.loop.modes.mode
    assert _until(lambda: "Stop reset by remote operator op-a: idle" in _text(page), 20), _text(page)
    start = st.loop.stats.frames
    assert wait_for(lambda: st.loop.stats.frames >= start + 20, 10.0)
    moved = float(np.max(np.abs(np.array(robot.joints_deg()) - before)))
    print(f"largest joint motion across the page's reset: {moved:.4f} deg")
    assert moved < 0.05
    press(page.get_by_role("button", name="Picking ready"))
    assert _until(lambda: st.loop.modes.mode == "ready"), _text(page)
    page.close()
