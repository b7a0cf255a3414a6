"""Opening the camera a spec names (camera/spec.py says what a spec may be): the one factory above the
spec, the detector and the capture thread, so none of them imports another back."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from palmpick.camera.detect import find_cameras
from palmpick.camera.spec import CameraSpec, parse_spec
from palmpick.camera.usb import UsbCamera
from palmpick.errors import DeviceNotFound

log = logging.getLogger(__name__)


def open_camera(
    spec: str | int | CameraSpec,
    *,
    root: str | Path = "/",
    **options: Any,  # UsbCamera's keywords
) -> UsbCamera | None:
    """The camera a spec names, started, or None for `none` and for an `auto` that finds nothing.

    `auto` takes the first capture device that opens and logs why there is none; a named device, file or
    URL that is missing or does not open raises DeviceNotFound naming it (never a switch to another one).
    `options` go to UsbCamera (width, height, fps, loop, timeouts, backoff). `root` is the filesystem root
    the devices are looked for under (a test's fake sysfs).
    """
    parsed = spec if isinstance(spec, CameraSpec) else parse_spec(spec)
    if parsed.kind == "none":
        log.info("camera: none asked for")
        return None
    if parsed.kind == "auto":
        cam, reason = auto_camera(root=root, **options)
        if cam is None:
            log.warning("camera auto: no camera (%s)", reason)
        return cam
    return UsbCamera(parsed, **options)


def auto_camera(
    *,
    root: str | Path = "/",
    **options: Any,  # UsbCamera's keywords
) -> tuple[UsbCamera | None, str]:
    """(camera, "") for the first capture device that opens, else (None, the reason)."""
    found = find_cameras(root)
    if not found:
        sysfs = Path(root) / "sys/class/video4linux"
        return (
            None,
            f"no V4L2 capture device under {sysfs} (is a camera plugged in? `v4l2-ctl --list-devices`)",
        )
    failures: list[str] = []
    for info in found:
        try:
            cam = UsbCamera(CameraSpec("device", info.path), **options)
        except DeviceNotFound as exc:
            failures.append(str(exc))
            continue
        log.info("camera auto: %s", info)
        return cam, ""
    return None, "no capture device opened: " + "; ".join(failures)
