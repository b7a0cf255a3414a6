"""What `--camera SPEC` may say: auto | none | /dev/videoN | N | FILE | URL (opening it: camera/opening.py)."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Literal
from urllib.parse import urlsplit, urlunsplit

from palmpick.errors import ConfigError

Kind = Literal["none", "auto", "device", "file", "url"]
SPEC_HELP = "auto, none, /dev/videoN, N (= /dev/videoN), a video file, or a URL (http://, rtsp://, ...)"
_SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*://")


@dataclass(frozen=True)
class CameraSpec:
    kind: Kind
    target: str = ""  # the device path, file path or URL; "" for none and auto

    @property
    def label(self) -> str:
        """The target as it may be logged and shown: a URL's password is hidden."""
        return redact(self.target) if self.kind == "url" else self.target


def parse_spec(spec: str | int) -> CameraSpec:
    """Classify a camera spec; a malformed one raises ConfigError("camera", ...) naming what is wrong."""
    if isinstance(spec, bool) or not isinstance(spec, str | int):
        raise ConfigError("camera", f"expected {SPEC_HELP}; got {spec!r}")
    if isinstance(spec, int):
        spec = str(spec)
    text = spec.strip()
    if not text:
        raise ConfigError("camera", f"empty camera spec; use {SPEC_HELP}")
    low = text.lower()
    if low in ("none", "off"):
        return CameraSpec("none")
    if low == "auto":
        return CameraSpec("auto")
    if re.fullmatch(r"[+-]?\d+", text):
        n = int(text)
        if n < 0:
            raise ConfigError("camera", f"a device number is /dev/videoN with N >= 0; got {text!r}")
        return CameraSpec("device", f"/dev/video{n}")
    if text.startswith("/dev/"):  # /dev/videoN, or a stable /dev/v4l/by-id/... link
        return CameraSpec("device", text)
    if _SCHEME.match(text):
        if not urlsplit(text).netloc and not text.lower().startswith("file://"):
            raise ConfigError("camera", f"URL {redact(text)!r} names no host")
        return CameraSpec("url", text)
    return CameraSpec("file", str(Path(text).expanduser()))


def redact(url: str) -> str:
    """rtsp://user:secret@cam/stream -> rtsp://user:***@cam/stream (logs and the page never show it)."""
    parts = urlsplit(url)
    if parts.password is None:
        return url
    host = parts.hostname or ""
    if parts.port is not None:
        host = f"{host}:{parts.port}"
    return urlunsplit(parts._replace(netloc=f"{parts.username}:***@{host}"))
