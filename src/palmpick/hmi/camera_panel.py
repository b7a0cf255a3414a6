"""The robot's camera on the page: an image and a status line in a viser container, refreshed by a thread
of its own.

The thread is the only one that calls the camera (RobotView.camera) and closes it (RobotView.camera_close):
a simulated camera's GL context, or its render process, belongs to the thread that renders. A robot switch
(`show`) is handed to that thread, which closes the old camera before it calls the new one.

A frame goes to the page only when it is new (the camera returns None, or the same array, when nothing
changed): every image is a websocket message to every browser, and the newest frame is the only one sent
(a frame that is late is dropped, never queued behind the next).

On a page served by palmpick (`mounts`: hmi/viser_gate.py) the image is a <canvas> fed by the camera
stream (hmi/camera_stream.py: binary JPEG messages, decoded and drawn by a worker off the page's main
thread, so the 3D view's software WebGL frames do not hold it back); without mounts, a viser image.
Before a frame is encoded, `overlay` (image -> image) draws on it, then `stamp` (the benchmark's).
"""

from __future__ import annotations

import contextlib
import logging
import math
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np

from palmpick.hmi import camera_stream
from palmpick.hmi.robot_view import RobotView

log = logging.getLogger(__name__)

BLANK = np.zeros((120, 160, 3), dtype=np.uint8)  # what the panel shows while no camera gives a frame
TIMED = 300  # frames whose cost is kept (10 s at 30 Hz)
JPEG_QUALITY = 80  # fixed: a 320x240 frame is ~10-15 kB, decoded by the page in about a millisecond

# (image, frame number, time.monotonic() just before the camera was asked for it) -> the image to send
Stamp = Callable[[np.ndarray, int, float], np.ndarray]
Overlay = Callable[[np.ndarray], np.ndarray]  # what the operator is shown on the frame (drawn before sending)
CANVAS_SIZE = (320, 240)  # the canvas before the first frame (it takes each frame's own size)


class CameraPanel:
    """`CameraPanel(gui, view, hz)` adds the image and its note to gui's current container (or to
    `container`, a viser folder / tab, when given) and starts refreshing it at `hz` (0: never calls the
    camera). With `mounts` (the server's, hmi/viser_gate.py) the frames go by the camera stream. `close()`
    stops the thread, which closes the camera it was calling."""

    def __init__(
        self,
        gui: Any,
        view: RobotView,
        hz: float,
        *,
        container: Any = None,
        order: float | None = None,
        flush: Callable[[], None] | None = None,
        mounts: Any = None,
    ) -> None:
        self.hz = float(hz)
        self._view = view
        self._pending: RobotView | None = None
        self._flush = flush  # the server's flush: a frame leaves now, not at viser's next message window
        self.overlay: Overlay | None = None
        self.stamp: Stamp | None = None  # benchmarks/interface.py marks each frame it times
        self.frames_sent = 0
        self.shown: np.ndarray = BLANK  # the newest frame sent (after the overlay and the stamp)
        self.stream: camera_stream.CameraStream | None = None
        if mounts is not None:
            self.stream = camera_stream.CameraStream().mount(mounts)
        # the last frames' cost here (ms): the camera's call (a render, or a USB frame), and the JPEG
        # encoding with the hand-over to the camera stream (or to viser's message buffer)
        self.camera_ms: deque[float] = deque(maxlen=TIMED)
        self.send_ms: deque[float] = deque(maxlen=TIMED)
        self._last: np.ndarray | None = None
        self._stop = threading.Event()
        with container if container is not None else contextlib.nullcontext():
            if self.stream is not None:
                self.image = None
                self.canvas = gui.add_html(camera_stream.canvas_html(*CANVAS_SIZE), order=order)
                self.stream.publish(camera_stream.encode_jpeg(BLANK, JPEG_QUALITY))
            else:
                self.image = gui.add_image(
                    BLANK, label="camera", format="jpeg", jpeg_quality=JPEG_QUALITY, order=order
                )
            self.note = gui.add_markdown(view.camera_note)
        self._thread = threading.Thread(target=self._run, name="hmi-camera", daemon=True)
        self._thread.start()

    def show(self, view: RobotView) -> None:
        """Show another robot's camera; applied by the panel's thread (it closes the old camera)."""
        self._pending = view

    def _apply(self, view: RobotView) -> None:
        self._close_camera()
        self._view = view
        self._last = None
        if view.camera is None:
            self._send(BLANK)
        _show(self.note, view.camera_note)

    def _run(self) -> None:
        period = 1.0 / self.hz if self.hz > 0 else math.inf
        next_at = time.monotonic()
        while not self._stop.wait(
            0.1 if period == math.inf else min(max(0.0, next_at - time.monotonic()), 0.1)
        ):
            try:
                pending, self._pending = self._pending, None
                if pending is not None:
                    self._apply(pending)
                if period == math.inf or time.monotonic() < next_at:
                    continue
                # the next tick from this one's time, not from now: a slow render does not slow the rate,
                # and a tick missed is skipped, never caught up (the newest frame only)
                next_at = max(next_at + period, time.monotonic())
                self._tick()
            except Exception:  # noqa: BLE001 - the page must keep its camera whatever one frame holds
                log.exception("camera refresh failed")
        self._close_camera()

    def _tick(self) -> None:
        view = self._view
        if view.camera is None:
            return
        asked, t0 = time.monotonic(), time.perf_counter()
        img = view.camera()
        if img is not None and img is not self._last:
            t1 = time.perf_counter()
            self._last = img
            self.frames_sent += 1
            if self.overlay is not None:
                img = self.overlay(img)
            if self.stamp is not None:
                img = self.stamp(img, self.frames_sent, asked)
            self._send(img)
            self.camera_ms.append((t1 - t0) * 1000)
            self.send_ms.append((time.perf_counter() - t1) * 1000)
        if view.camera_status is not None:
            _show(self.note, view.camera_status())

    def _send(self, img: np.ndarray) -> None:
        self.shown = img
        if self.stream is not None:
            self.stream.publish(camera_stream.encode_jpeg(img, JPEG_QUALITY))
            return
        if self.image is None:  # __init__ makes one whenever there is no stream
            raise RuntimeError("the camera panel has neither a stream nor an image to show a frame in")
        self.image.image = img
        if self._flush is not None:
            self._flush()  # out now, not at viser's next message window

    def _close_camera(self) -> None:
        """In the panel's thread, which called camera(): a GL context is bound to its thread."""
        close = self._view.camera_close
        if close is not None:
            try:
                close()
            except Exception:  # noqa: BLE001 - an old camera that fails to close must not keep the new one out
                log.exception("closing the camera failed")

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)

    def alive(self) -> bool:
        return self._thread.is_alive()


def _show(handle: Any, text: str) -> None:
    if handle.content != text:
        handle.content = text
