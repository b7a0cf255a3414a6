"""The robot's camera for the operator interface: a USB (V4L2) camera, an IP camera's stream, or a file.

    cam = open_camera("auto")            # or "none", "/dev/video0", "0", "clip.avi", "http://cam:8080/?action=stream"
    if cam is not None:
        render, close = camera_feed(cam)  # RobotView(camera=render, camera_close=close)

OpenCV (the `camera` extra) is imported only when a camera is opened. See docs/camera.md.
"""

from palmpick.camera._cv import OpenCVMissing
from palmpick.camera.detect import CameraInfo, find_cameras
from palmpick.camera.feed import camera_feed, no_signal
from palmpick.camera.opening import auto_camera, open_camera
from palmpick.camera.spec import CameraSpec, parse_spec
from palmpick.camera.usb import CameraStatus, Frame, UsbCamera

__all__ = [
    "CameraInfo",
    "CameraSpec",
    "CameraStatus",
    "Frame",
    "OpenCVMissing",
    "UsbCamera",
    "auto_camera",
    "camera_feed",
    "find_cameras",
    "no_signal",
    "open_camera",
    "parse_spec",
]
