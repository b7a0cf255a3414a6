"""Dragging the hand in the page: the gizmo's update (viser's own client message, sent over a real
WebSocket) moves the dragged hand, and the real loop steers the simulated arm toward the new target."""

from __future__ import annotations

import asyncio

import msgspec
import numpy as np
import pytest
import viser
from websockets.asyncio.client import connect

from palmpick.config import load_config
from palmpick.hmi import scene3d
from palmpick.hmi.live import start_live
from palmpick.hmi.server import ServeOptions
from tests._wait import until as _until


def test_dragging_the_gizmo_steers_the_arm() -> None:
    live = start_live(load_config(), "sim", "dragged", ServeOptions(port=0, camera_hz=0), None, fruits=2)
    try:
        live.interface.control.set_mode("ready")
        assert _until(lambda: live.loop.tracking)
        assert _until(lambda: live.loop.latest.get("target") is not None)
        x_centre = live.loop.latest["target"].target_m[0]
        assert x_centre == pytest.approx(0.0, abs=0.01)  # the box's centre maps to theta = 90 deg (eq. 28)

        moved = scene3d.leap_to_scene((60.0, 200.0, 0.0))  # 60 mm to the operator's right
        port = live.interface.port

        async def drag() -> None:
            async with connect(
                f"ws://127.0.0.1:{port}",
                origin=f"http://127.0.0.1:{port}",
                subprotocols=[f"viser-v{viser.__version__}"],
            ) as ws:
                await ws.recv()
                msg = {
                    "type": "TransformControlsUpdateMessage",
                    "name": "/operator/drag",
                    "wxyz": [1.0, 0, 0, 0],
                    "position": [float(v) for v in moved],
                    "owner": "",
                }
                await ws.send(msgspec.msgpack.encode(msg))
                await asyncio.sleep(0.5)

        asyncio.run(drag())
        assert _until(lambda: live.interface.extras.dragged_hand.palm == pytest.approx((60.0, 200.0, 0.0)), 5)
        # hand to the right -> waist toward 30 deg -> the target moves to +x0, and the arm follows it
        assert _until(lambda: live.loop.latest["target"].target_m[0] > 0.03, 10)
        q1 = np.array(live.robot.joints_deg())
        assert _until(lambda: live.robot.joints_deg()[0] < 85.0, 10), q1  # the waist turned
    finally:
        live.close(park=False)
