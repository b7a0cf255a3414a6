"""The browser interface at the operator's station shows the remote robot and stops it (real chromium).

`palmpick operator --serve` runs the hmi/ page on RemoteControl and the robot's published topics: the
page's measured joints are the remote arm's (moved by the replayed hand), and its EMERGENCY STOP goes over
Zenoh to the robot station, which stops and acknowledges.
"""

from __future__ import annotations

import signal

import pytest

from tests._browser import open_tab
from tests._remote_helpers import PRIORITY, free_port, recording, wait_for
from tests.conftest import need_extra
from tests.test_hmi_browser import _measured, _text, _until, in_browser, press
from tests.test_remote_processes import Proc

pytestmark = pytest.mark.browser
need_extra("zenoh")
need_extra("playwright")


def test_operator_page_shows_the_remote_arm_and_its_stop_reaches_the_robot():
    port, http = free_port(), free_port()
    robot = Proc(
        "robot-station", "--id", "r1", "--listen", f"tcp/127.0.0.1:{port}", "--fruits", "2", *PRIORITY
    )
    procs = [robot]
    try:
        assert wait_for(lambda: robot.find(lambda x: x.get("type") == "ready"), 60.0), robot.lines
        op = Proc(
            "operator",
            "--id",
            "op-a",
            "--robot-id",
            "r1",
            "--connect",
            f"tcp/127.0.0.1:{port}",
            "--hand",
            f"replay:{recording()}",
            "--loop",
            "--engage",
            "--serve",
            "--port",
            str(http),
            "--seconds",
            "120",
        )
        procs.append(op)
        ui = wait_for(lambda: op.find(lambda x: x.get("type") == "interface"), 60.0)
        assert ui, op.lines
        in_browser(_scenario, ui["url"], robot)
        ack = wait_for(lambda: robot.find(lambda x: x.get("event") == "estop"), 10.0)
        assert ack and ack["by"] == "op-a" and ack["mode"] == "stopped"
    finally:
        for p in procs:
            if p.p.poll() is None:
                p.p.send_signal(signal.SIGTERM)
                p.wait(30)


def _scenario(browser, url, robot) -> None:
    page = browser.new_page(viewport={"width": 1200, "height": 860})
    page.goto(url)
    page.get_by_role("button", name="EMERGENCY STOP").wait_for(timeout=30_000)
    # the remote arm follows the replayed hand away from the ready pose's waist of 90 deg
    moved = _until(lambda: (q := _measured(page)) and abs(q[0] - 90.0) > 5.0 and q, 40)
    assert moved, _text(page)
    assert "Mode: ready" in _text(page)
    open_tab(page, "Hand")
    assert "Hand: right" in _text(page)  # the operator's own hand, in the hand monitor
    open_tab(page, "Operate")  # the joint readouts again
    press(page.get_by_role("button", name="EMERGENCY STOP"))
    assert _until(lambda: "Mode: stopped" in _text(page), 20), _text(page)
    q1 = _measured(page)
    _until(lambda: False, 1.0)
    assert _measured(page) == pytest.approx(q1, abs=0.3), "the remote arm moved after the stop"
