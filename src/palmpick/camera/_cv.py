"""OpenCV, imported only when a camera is opened: the rest of palmpick runs without it."""

from __future__ import annotations

import os
from types import ModuleType

from palmpick.errors import PalmpickError

INSTALL_HINT = "pip install 'palmpick[camera]' (it brings opencv-python-headless)"


class OpenCVMissing(PalmpickError):
    """The camera needs OpenCV and it is not installed."""


def load_cv2() -> ModuleType:
    # OpenCV's V4L2 backend waits 10 s per frame of a stalled camera by default, and reads this once, at
    # the first capture; 2 s lets an unplugged camera be noticed and closed quickly. setdefault: a value
    # the user exported wins.
    os.environ.setdefault("OPENCV_VIDEOIO_V4L_SELECT_TIMEOUT", "2")
    try:
        import cv2
    except ImportError as exc:
        raise OpenCVMissing(f"the robot camera needs OpenCV, which is not installed: {INSTALL_HINT}") from exc
    return cv2
