"""The robot's camera on the page: the simulator's on the simulated arm, a USB / IP camera (palmpick.camera)
when `--camera` names one, and a line saying why there is none. The camera here is a real video file read
by OpenCV (this machine has no /dev/video*): the same capture path a webcam takes after it opens."""

from __future__ import annotations

from pathlib import Path

import cv2  # the camera extra (opencv-python-headless), part of .[all]: a missing one fails, never skips
import numpy as np
import pytest

from palmpick.config import load_config
from palmpick.errors import DeviceNotFound
from palmpick.hmi.live import start_live
from palmpick.hmi.server import ServeOptions
from tests._wait import until as _until


def _red_clip(path: Path, frames: int = 30) -> Path:
    out = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 15.0, (320, 240))
    assert out.isOpened()
    for i in range(frames):
        img = np.zeros((240, 320, 3), np.uint8)
        img[:, :, 2] = 230  # red in OpenCV's BGR
        img[:20, : 10 * (i + 1)] = 255  # a growing white bar: the frames differ
        out.write(img)
    out.release()
    return path


def test_a_named_camera_feeds_the_page_and_says_its_state(tmp_path: Path) -> None:
    clip = _red_clip(tmp_path / "cam.avi")
    live = start_live(
        load_config(), "sim", "dragged", ServeOptions(port=0), None, fruits=1, camera_spec=str(clip)
    )
    try:
        ui = live.interface

        def red_shown():
            img = ui.camera.shown
            low = img[img.shape[0] // 2 :]  # below the white bar
            return low[:, :, 0].mean() > 150 and low[:, :, 2].mean() < 60

        assert _until(red_shown), "the camera's red frames never reached the page (or came BGR)"
        assert _until(lambda: "streaming" in ui.camera.note.content), ui.camera.note.content
        # after a switch to another arm it is the same camera, still streaming: opened once per session
        cam = live.camera._cam  # noqa: SLF001
        assert live.connect("sim").startswith("connected")
        assert _until(lambda: "streaming" in ui.camera.note.content), ui.camera.note.content
        assert live.camera._cam is cam and cam.status().reconnects == 0  # noqa: SLF001
        frames = cam.status().frames
        assert _until(lambda: cam.status().frames > frames + 3)
    finally:
        live.close(park=False)
    assert cam.status().state == "closed"  # the session closed it


def test_a_missing_camera_is_named_and_nothing_opens(tmp_path: Path) -> None:
    with pytest.raises(DeviceNotFound, match="/dev/video9"):
        start_live(
            load_config(), "sim", "dragged", ServeOptions(port=0), None, fruits=1, camera_spec="/dev/video9"
        )


def test_the_simulated_arm_shows_its_own_camera_and_auto_on_a_real_arm_says_why_none(tmp_path: Path) -> None:
    from palmpick.hmi.robot_view import SharedCamera

    live = start_live(load_config(), "sim", "dragged", ServeOptions(port=0), None, fruits=1)
    try:
        assert live.interface.camera.note.content == "the simulator's gripper camera"
    finally:
        live.close(park=False)
    # this machine has no capture device: auto says so, and no camera is opened
    fields = SharedCamera("auto").fields()
    assert "camera" not in fields and "no V4L2 capture device" in fields["camera_note"]
    assert SharedCamera("none").fields() == {"camera_note": "no camera (--camera none)"}


@pytest.mark.parametrize("camera_hz", [0.0, 5.0])
def test_camera_hz_zero_never_calls_the_camera(camera_hz: float) -> None:
    """`camera_hz = 0` shows no camera and never starts one (a sim camera is a render process of its own);
    at 5 Hz the same page calls it: the count below would see a call."""
    import threading

    from palmpick.control.loop import ControlLoop
    from palmpick.hmi.live import LockedControl
    from palmpick.hmi.robot_view import RobotView
    from palmpick.hmi.server import Extras, OperatorInterface
    from palmpick.robots.sim.robot import SimRobot
    from palmpick.robots.sim.scene import make_scene

    calls = []

    def camera():
        calls.append(1)
        return np.zeros((120, 160, 3), np.uint8)

    cfg = load_config()
    sim = SimRobot(cfg, make_scene(cfg, 1, 3))
    loop = ControlLoop(cfg, sim, sim.clock)
    loop.start()
    ui = OperatorInterface(
        LockedControl(loop, threading.RLock()),
        loop.bus,
        cfg,
        ServeOptions(port=0, camera_hz=camera_hz, refresh_hz=20.0),
        Extras(robot=RobotView(name="sim", camera=camera)),
    )
    try:
        renders = _until(lambda: ui.camera.alive() and len(calls) >= 2, 1.5)
    finally:
        ui.close()
    if camera_hz > 0:
        assert renders, calls
    else:
        assert calls == []  # not even once at the start


def test_the_panel_swaps_cameras_in_its_own_thread_and_sends_only_new_frames() -> None:
    """A robot switch closes the old camera in the thread that called it (a GL context is bound to its
    thread) before the new one is called; a camera that hands back the same frame sends nothing."""
    import threading

    from palmpick.hmi.camera_panel import CameraPanel
    from palmpick.hmi.robot_view import RobotView
    from palmpick.hmi.security import AccessPolicy
    from palmpick.hmi.viser_gate import open_viser

    log: list[tuple[str, str]] = []
    still = np.full((240, 320, 3), 90, np.uint8)

    def camera(name: str):
        def render():
            log.append((name, threading.current_thread().name))
            return still  # the same array every call: nothing new to send

        return render

    def close(name: str):
        return lambda: log.append((f"close {name}", threading.current_thread().name))

    server = open_viser(AccessPolicy(host="127.0.0.1"), 0, label="test")
    try:
        a = RobotView(name="a", camera=camera("a"), camera_close=close("a"), camera_note="A")
        panel = CameraPanel(server.gui, a, 30.0)
        assert _until(lambda: sum(1 for n, _ in log if n == "a") >= 5, 5.0), log
        assert panel.frames_sent == 1  # five calls, one frame
        panel.show(RobotView(name="b", camera=camera("b"), camera_close=close("b"), camera_note="B"))
        assert _until(lambda: sum(1 for n, _ in log if n == "b") >= 3, 5.0), log
        assert panel.note.content == "B"
        panel.close()
    finally:
        server.stop()
    names = [n for n, _ in log]
    assert names.index("close a") < names.index("b")  # the old camera closed before the new one is called
    assert "a" not in names[names.index("close a") :]  # and never called again
    assert names[-1] == "close b"  # close() closes the camera in use
    assert {t for _, t in log} == {"hmi-camera"}  # every call and close in the panel's thread
    assert panel.frames_sent == 2  # a's frame, then b's (another camera: shown even if the same pixels)


def test_a_still_simulated_arm_is_not_rendered_again() -> None:
    """The same joint positions give the very frame returned last (the panel sends nothing for it); a turn
    of the waist gives a new, different picture; a change below CameraProcess's STILL does not."""
    import threading
    import time

    from palmpick.robots.sim.camera_process import STILL, CameraProcess
    from palmpick.robots.sim.robot import SimRobot
    from palmpick.robots.sim.scene import make_scene

    cfg = load_config()
    sim = SimRobot(cfg, make_scene(cfg, 3, 1))
    cam = CameraProcess(sim, threading.RLock(), (240, 320), name="gripper_cam")
    try:
        end = time.monotonic() + 60
        while (first := cam()) is None and time.monotonic() < end:
            time.sleep(0.1)
        assert first is not None and cam.renders == 1
        assert cam() is first and cam() is first and cam.renders == 1
        sim.data.qpos[0] += STILL / 10  # far below a pixel
        assert cam() is first and cam.renders == 1
        sim.data.qpos[1] += 0.3  # the shoulder pitches 17 degrees: the floor moves in the view
        turned = cam()
        assert turned is not first and cam.renders == 2
        moved = (np.abs(turned.astype(int) - first.astype(int)).max(axis=2) > 10).mean()
        assert moved > 0.05, moved  # the view changed (a share of its pixels)
    finally:
        cam.close()
