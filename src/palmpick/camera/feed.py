"""The camera as the operator interface wants it: Extras.camera (render) and Extras.camera_close (close).

render() is polled by the camera panel's thread (hmi/camera_panel.py, at ServeOptions.camera_hz): it hands
over a frame only when a new one came (None otherwise: the page keeps what it shows and sends nothing over
the websocket), and once, when the feed has gone quiet for stale_s, the last frame dimmed under a red
"NO SIGNAL" banner, so a frozen picture is never taken for a live one.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import numpy as np

from palmpick.camera.usb import UsbCamera
from palmpick.errors import ConfigError


def camera_feed(
    cam: UsbCamera, *, stale_s: float = 2.0
) -> tuple[Callable[[], np.ndarray | None], Callable[[], None]]:
    """(render, close) for Extras.camera / Extras.camera_close."""
    if isinstance(stale_s, bool) or not isinstance(stale_s, int | float) or not stale_s > 0:
        raise ConfigError("camera.stale_s", f"must be a positive number of seconds; got {stale_s!r}")
    shown = {"seq": 0, "marked": False}
    lock = threading.Lock()  # render is meant for one thread; the lock makes a second caller harmless

    def render() -> np.ndarray | None:
        frame = cam.newest()
        if frame is None:
            return None
        with lock:
            if frame.seq != shown["seq"]:
                shown["seq"], shown["marked"] = frame.seq, False
                return frame.image
            if not shown["marked"] and time.monotonic() - frame.stamp > stale_s:
                shown["marked"] = True
                return no_signal(frame.image)
        return None

    return render, cam.close


def no_signal(image: np.ndarray) -> np.ndarray:
    """The image dimmed to a third, a red frame around it and NO SIGNAL across it."""
    import cv2

    out = (image.astype(np.uint16) // 3).astype(np.uint8)
    h, w = out.shape[:2]
    t = max(2, min(h, w) // 40)
    red = (220, 30, 30)  # RGB
    out[:t], out[-t:], out[:, :t], out[:, -t:] = red, red, red, red
    scale = max(0.4, w / 400)
    (tw, th), _ = cv2.getTextSize("NO SIGNAL", cv2.FONT_HERSHEY_SIMPLEX, scale, 2)
    cv2.putText(
        out, "NO SIGNAL", ((w - tw) // 2, (h + th) // 2), cv2.FONT_HERSHEY_SIMPLEX, scale, red, 2, cv2.LINE_AA
    )
    return out
