"""The serial link's line callback (link/transport.py `SerialLink.on_line`), against the firmware emulator
over a real pty: every whole line that goes out and comes back is reported once, in order, as the page's
sent / received areas show it (paper 2.8.3), and nothing of the link is replaced to see them."""

from __future__ import annotations

import pytest

from palmpick.link.transport import SerialLink
from palmpick.robots.lower import open_lower
from palmpick.session import Stamp, watch_serial
from tests.lower_fixtures import emulator, quick_cfg  # noqa: F401


@pytest.fixture
def robot(emulator, quick_cfg):  # noqa: F811
    r = open_lower(emulator.port, quick_cfg)
    yield r
    r.close()


def test_each_line_out_and_back_is_reported_once(robot):
    link: SerialLink = robot.link
    lines: list[tuple[str, str]] = []
    link.on_line = lambda direction, line: lines.append((direction, line))
    reply = link.request("s")  # a status request: one line out, its 'A' reply back
    tx = [line for d, line in lines if d == "tx"]
    rx = [line for d, line in lines if d == "rx"]
    assert len(tx) == 1 and tx[0].startswith(f"s {reply.seq}*"), lines
    assert any(line.startswith(f"A {reply.seq} ") for line in rx), lines
    assert all(not line.endswith(("\r", "\n")) for _, line in lines)  # whole lines, without their ends
    # observed through the declared callback: no method of the link was replaced on the instance
    assert not {"_write", "_readline", "send_line"} & set(vars(link))


def test_the_session_publishes_the_lower_computers_lines(robot):
    assert robot.capabilities.serial_lines  # declared, not probed
    events: list[tuple[str, int, dict]] = []
    stamp = Stamp()
    stamp.us = 1234
    watch_serial(robot, lambda topic, ts, p: events.append((topic, ts, p)), stamp)
    robot.link.request("s")
    topics = [t for t, _, _ in events]
    assert topics[0] == "serial/tx" and "serial/rx" in topics, topics
    assert all(ts == 1234 for _, ts, _ in events)  # timed with the frame being run
