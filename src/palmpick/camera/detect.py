"""Which V4L2 capture devices this machine has: /dev/videoN with sysfs's human name.

A USB webcam makes two nodes (video0 to capture, video1 for UVC metadata), a Raspberry Pi lists its codec
and ISP nodes as video10..31, and a v4l2loopback with nothing feeding it offers no capture: only nodes that
can capture are listed. The authority is the driver's answer to VIDIOC_QUERYCAP; when the node cannot be
asked (no permission, or a directory layout that is not a live /dev) sysfs's `index` decides: 0 is the
first node a driver made for its device, the one that captures.
"""

from __future__ import annotations

import errno
import fcntl
import logging
import os
import re
import stat
import struct
from dataclasses import dataclass
from pathlib import Path

log = logging.getLogger(__name__)

# struct v4l2_capability (linux/videodev2.h): driver[16] card[32] bus_info[32] version capabilities
# device_caps reserved[3], 104 bytes; VIDIOC_QUERYCAP = _IOR('V', 0, struct v4l2_capability)
_CAPABILITY = struct.Struct("<16s32s32sIII12x")
VIDIOC_QUERYCAP = (2 << 30) | (_CAPABILITY.size << 16) | (ord("V") << 8) | 0
CAP_VIDEO_CAPTURE = 0x00000001
CAP_VIDEO_CAPTURE_MPLANE = 0x00001000
CAP_VIDEO_M2M_MPLANE = 0x00004000
CAP_VIDEO_M2M = 0x00008000
CAP_DEVICE_CAPS = 0x80000000


@dataclass(frozen=True)
class CameraInfo:
    path: str  # the device node, /dev/videoN
    name: str  # sysfs's name, e.g. "HD Webcam: HD Webcam"
    index: int  # N
    accessible: bool = True  # False: the node is there but this user may not open it (the `video` group)

    def __str__(self) -> str:
        note = "" if self.accessible else ", no permission: add the user to the 'video' group"
        return f"{self.path} ({self.name}{note})"


@dataclass(frozen=True)
class Capability:
    driver: str
    card: str
    bus_info: str
    caps: int  # the device node's own capabilities (device_caps when the driver reports them)

    @property
    def can_capture(self) -> bool:
        # a memory-to-memory codec also says "capture"; it converts frames, it does not see anything
        if self.caps & (CAP_VIDEO_M2M | CAP_VIDEO_M2M_MPLANE):
            return False
        return bool(self.caps & (CAP_VIDEO_CAPTURE | CAP_VIDEO_CAPTURE_MPLANE))


def parse_capability(raw: bytes) -> Capability:
    """A VIDIOC_QUERYCAP answer; ValueError when it is not the 104 bytes the kernel writes."""
    if len(raw) != _CAPABILITY.size:
        raise ValueError(f"v4l2_capability is {_CAPABILITY.size} bytes, got {len(raw)}")
    driver, card, bus, _version, caps, device_caps = _CAPABILITY.unpack(raw)

    def text(b: bytes) -> str:
        return b.split(b"\0", 1)[0].decode("utf-8", "replace")

    node_caps = device_caps if caps & CAP_DEVICE_CAPS else caps
    return Capability(text(driver), text(card), text(bus), node_caps)


def query_capability(path: str | Path) -> Capability:
    """Ask a device node what it is. OSError as the kernel gives it (ENOTTY: not a V4L2 device)."""
    # O_NONBLOCK: opening a capture node must never wait on the device; QUERYCAP starts no streaming
    fd = os.open(path, os.O_RDWR | os.O_NONBLOCK)
    try:
        buf = bytearray(_CAPABILITY.size)
        fcntl.ioctl(fd, VIDIOC_QUERYCAP, buf, True)
        return parse_capability(bytes(buf))
    finally:
        os.close(fd)


def find_cameras(root: str | Path = "/") -> list[CameraInfo]:
    """The capture devices under `root` (/ on a real machine), in device-number order."""
    root = Path(root)
    sysfs = root / "sys/class/video4linux"
    if not sysfs.is_dir():
        return []
    found = []
    for entry in sysfs.iterdir():
        m = re.fullmatch(r"video(\d+)", entry.name)
        if m is None:  # v4l-subdevN, swradioN, ...: not video nodes
            continue
        info = _examine(entry, root / "dev" / entry.name, int(m.group(1)))
        if info is not None:
            found.append(info)
    return sorted(found, key=lambda c: c.index)


def _examine(entry: Path, node: Path, index: int) -> CameraInfo | None:
    name = _read(entry / "name") or entry.name
    try:
        mode = node.stat().st_mode  # follows a link, as opening the node would
    except OSError:
        log.debug("%s: sysfs lists it but there is no %s", entry.name, node)
        return None
    accessible = True
    if stat.S_ISCHR(mode):
        try:
            cap = query_capability(node)
        except OSError as exc:
            if exc.errno in (errno.EACCES, errno.EPERM):
                accessible = False  # sysfs decides; listed with the permission note
            elif exc.errno == errno.EBUSY:
                pass  # held exclusively by another program: sysfs decides, opening it will say more
            else:  # ENOTTY/EINVAL: not a V4L2 node; ENODEV/ENXIO: unplugged meanwhile
                log.debug("%s: VIDIOC_QUERYCAP failed: %s", node, exc)
                return None
        else:
            if not cap.can_capture:
                log.debug("%s (%s): not a capture node (caps 0x%08x)", node, name, cap.caps)
                return None
            return CameraInfo(str(node), name, index)
    if _read(entry / "index") not in ("", "0"):
        return None
    return CameraInfo(str(node), name, index, accessible)


def _read(path: Path) -> str:
    try:
        return path.read_text().strip()
    except OSError:
        return ""
