"""What crosses the network: one envelope around every message, and the bodies, encoded as JSON.

Envelope (docs/remote.md): {"v": 1, "kind", "src", "session", "seq", "t_ns", "body"}
- src: the sender's id (operator or robot); the robot also reads the operator from the key (keys.py);
- session: a random id the sender draws at start: a restarted operator starts a new sequence;
- seq: 1, 2, 3 ... per sender session and per kind; reordered or repeated messages are dropped;
- t_ns: the sender's wall clock (time.time_ns()) when it sent the message, for staleness (freshness.py).

JSON rather than a binary format: the hand message is ~300 bytes at 50-120 Hz, well inside what a LAN
or loopback carries, and a researcher can read it with `z_sub`. The camera is the one binary message.
"""

from __future__ import annotations

import json
import os
import threading
import time
from dataclasses import dataclass
from typing import Any

from palmpick.errors import PalmpickError
from palmpick.fields import is_finite_number, is_finite_vector, is_integer
from palmpick.hand.frame import Hand, HandFrame, InteractionBox

VERSION = 1
KINDS = ("hand", "event", "lease", "control", "estop", "reply", "state", "camera")
MAX_BYTES = 64 * 1024  # any JSON message above this is refused before parsing


class MessageError(PalmpickError, ValueError):
    """A message that cannot be acted on: malformed, wrong version, wrong kind, non-finite numbers."""


@dataclass(frozen=True)
class Envelope:
    kind: str
    src: str
    session: str
    seq: int
    t_ns: int
    body: dict[str, Any]


def new_session_id() -> str:
    return os.urandom(8).hex()


class Sender:
    """Numbers one sender's messages: a session id drawn once, a sequence per kind."""

    def __init__(self, src: str, session: str | None = None) -> None:
        self.src = src
        self.session = session or new_session_id()
        self._seq: dict[str, int] = {}
        self._lock = threading.Lock()

    def envelope(self, kind: str, body: dict[str, Any], t_ns: int | None = None) -> Envelope:
        with self._lock:
            seq = self._seq.get(kind, 0) + 1
            self._seq[kind] = seq
        return Envelope(kind, self.src, self.session, seq, time.time_ns() if t_ns is None else t_ns, body)

    def encode(self, kind: str, body: dict[str, Any], t_ns: int | None = None) -> bytes:
        return encode(self.envelope(kind, body, t_ns))


def encode(env: Envelope) -> bytes:
    if env.kind not in KINDS:
        raise MessageError(f"unknown kind {env.kind!r}")
    doc = {
        "v": VERSION,
        "kind": env.kind,
        "src": env.src,
        "session": env.session,
        "seq": env.seq,
        "t_ns": env.t_ns,
        "body": env.body,
    }
    # allow_nan=False: NaN is not JSON and must never be sent as a position
    try:
        return json.dumps(doc, separators=(",", ":"), allow_nan=False).encode()
    except ValueError as exc:
        raise MessageError(f"{env.kind}: {exc}") from exc


def _int(doc: dict, key: str, lo: int | None = None, default: int | None = None) -> int:
    v = doc.get(key, default)
    if not is_integer(v) or (lo is not None and v < lo):
        raise MessageError(f"{key} must be an integer{'' if lo is None else f' >= {lo}'}, got {v!r}")
    return v


def _str(doc: dict, key: str) -> str:
    v = doc.get(key)
    if not isinstance(v, str) or not 0 < len(v) <= 128:
        raise MessageError(f"{key} must be a non-empty string, got {v!r}")
    return v


def decode(data: bytes | bytearray | memoryview, kind: str | None = None) -> Envelope:
    """Parse and check an envelope; MessageError says what is wrong. The body is checked by its reader."""
    raw = bytes(data)
    if len(raw) > MAX_BYTES:
        raise MessageError(f"message of {len(raw)} bytes exceeds {MAX_BYTES}")
    try:
        doc = json.loads(raw, parse_constant=_no_constant)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise MessageError(f"not JSON: {exc}") from exc
    if not isinstance(doc, dict):
        raise MessageError("a message must be a JSON object")
    if doc.get("v") != VERSION:
        raise MessageError(f"version {doc.get('v')!r} not understood (this is v{VERSION})")
    k = doc.get("kind")
    if k not in KINDS:
        raise MessageError(f"unknown kind {k!r}")
    if kind is not None and k != kind:
        raise MessageError(f"expected a {kind} message, got {k}")
    body = doc.get("body")
    if not isinstance(body, dict):
        raise MessageError("body must be an object")
    return Envelope(
        k, _str(doc, "src"), _str(doc, "session"), _int(doc, "seq", 1), _int(doc, "t_ns", 0), body
    )


def _no_constant(name: str) -> float:
    raise MessageError(f"{name} is not a number palmpick accepts")


def _vec3(v: object, what: str) -> tuple[float, float, float]:
    if not is_finite_vector(v, 3):
        raise MessageError(f"{what} must be 3 finite numbers, got {v!r}")
    return (float(v[0]), float(v[1]), float(v[2]))


# -- the hand message: the operator's filtered steering hand ----------------------------------------------
def hand_body(frame: HandFrame, hand: Hand | None, palm_filtered_mm) -> dict[str, Any]:
    """The operator's part of a frame: the filtered palm of the steering hand (None: no hand in view)."""
    box = frame.interaction_box
    body: dict[str, Any] = {
        "t_dev_us": int(frame.timestamp_us),
        "frame_id": int(frame.frame_id),
        "present": hand is not None and palm_filtered_mm is not None,
        "box": None if box is None else {"center": list(box.center), "size": list(box.size)},
    }
    if hand is not None and palm_filtered_mm is not None:
        body.update(
            hand_id=int(hand.id),
            side=hand.side,
            confidence=hand.confidence,
            palm_mm=[float(c) for c in palm_filtered_mm],
            palm_raw_mm=[float(c) for c in hand.palm_position],
        )
    return body


def frame_from_hand_body(body: dict[str, Any]) -> HandFrame:
    """The robot's view of a hand message: a HandFrame whose one hand sits at the operator's filtered palm."""
    t = _int(body, "t_dev_us")
    fid = _int(body, "frame_id", default=0)
    box = None
    if body.get("box") is not None:
        b = body["box"]
        if not isinstance(b, dict):
            raise MessageError("box must be an object")
        size = _vec3(b.get("size"), "box.size")
        if min(size) <= 0:
            raise MessageError(f"box.size must be positive, got {size}")
        box = InteractionBox(_vec3(b.get("center"), "box.center"), size)
    present = body.get("present")
    if not isinstance(present, bool):
        raise MessageError(f"present must be true or false, got {present!r}")
    if not present:
        return HandFrame(t, fid, (), box)
    side = body.get("side")
    if side not in ("left", "right", None):
        raise MessageError(f"side must be left, right or null, got {side!r}")
    conf = body.get("confidence")
    if conf is not None and not is_finite_number(conf):
        raise MessageError(f"confidence must be a finite number or null, got {conf!r}")
    hid = _int(body, "hand_id", default=0)
    palm = _vec3(body.get("palm_mm"), "palm_mm")
    hand = Hand(
        id=hid,
        side=side,
        confidence=None if conf is None else float(conf),
        palm_position=palm,
        palm_velocity=None,
        palm_normal=None,
        direction=None,
        grab_strength=None,
        pinch_strength=None,
    )
    return HandFrame(t, fid, (hand,), box)


# -- the camera: a small header and raw RGB ---------------------------------------------------------------
def encode_image(src: str, seq: int, rgb, t_ns: int | None = None) -> bytes:
    """One camera frame: a JSON header line, then height*width*3 bytes of RGB (uint8)."""
    import numpy as np

    a = np.ascontiguousarray(rgb, dtype=np.uint8)
    if a.ndim != 3 or a.shape[2] != 3:
        raise MessageError(f"an image must be HxWx3, got {a.shape}")
    head = {
        "v": VERSION,
        "kind": "camera",
        "src": src,
        "seq": seq,
        "t_ns": time.time_ns() if t_ns is None else t_ns,
        "h": a.shape[0],
        "w": a.shape[1],
        "format": "rgb8",
    }
    return json.dumps(head, separators=(",", ":")).encode() + b"\n" + a.tobytes()


def decode_image(data: bytes | bytearray | memoryview):
    """(header, HxWx3 uint8 array); MessageError for a damaged frame."""
    import numpy as np

    raw = bytes(data)
    nl = raw.find(b"\n")
    if nl <= 0 or nl > 1024:
        raise MessageError("camera frame has no header")
    try:
        head = json.loads(raw[:nl])
    except json.JSONDecodeError as exc:
        raise MessageError(f"camera header: {exc}") from exc
    if not isinstance(head, dict) or head.get("v") != VERSION or head.get("format") != "rgb8":
        raise MessageError(f"camera header not understood: {head!r}")
    h, w = head.get("h"), head.get("w")
    if not (isinstance(h, int) and isinstance(w, int) and 0 < h <= 2160 and 0 < w <= 3840):
        raise MessageError(f"camera size {h}x{w} not accepted")
    pix = raw[nl + 1 :]
    if len(pix) != h * w * 3:
        raise MessageError(f"camera frame holds {len(pix)} bytes, {h}x{w} RGB needs {h * w * 3}")
    return head, np.frombuffer(pix, dtype=np.uint8).reshape(h, w, 3)
