"""The Leap WebSocket protocol as data: URLs, the server profiles palmpick's fake service speaks, and the
frame fields each protocol version and server carries.

Sources: leapjs 0.6.4 (lib/connection/base.js, lib/protocol.js: `ws://host:6437/vN.json`, N from 6 down,
a close with code 1001 before the version message makes it retry with N-1; the first message is
`{"version": N, "serviceVersion": ...}`; client messages `background`, `focused`, `optimizeHMD`,
`enableGestures`), the frame fields in ../shared/data/leap/README.md, and the UltraleapTrackingWebSocket
bridge's README (v6 only; hands and pointables, no gestures, interactionBox, stabilized positions,
tipVelocity or sphereRadius).
"""

from __future__ import annotations

import copy
import re
from dataclasses import dataclass
from typing import Any

DEFAULT_PORT = 6437
PATH_RE = re.compile(r"^/v(\d+)\.json$")
CLOSE_UNSUPPORTED = 1001  # leapjs: "1001 - an active connection is closed" -> retry with version - 1
CLIENT_FLAGS = ("background", "focused", "optimizeHMD", "enableGestures", "heartbeat")

# Fields that protocol v6 (Leap service 2.x) added; a v1..v5 client does not get them. Frames sent at a
# lower version lose these, which is how the v1-era recordings in ../shared/data/leap look.
V6_HAND_FIELDS = (
    "type",
    "confidence",
    "grabStrength",
    "pinchStrength",
    "armBasis",
    "armWidth",
    "elbow",
    "wrist",
)
V6_POINTABLE_FIELDS = (
    "type",
    "extended",
    "carpPosition",
    "mcpPosition",
    "pipPosition",
    "dipPosition",
    "btipPosition",
    "bases",
)
BRIDGE_HAND_DROP = ("stabilizedPalmPosition", "sphereRadius", "sphereCenter", "r", "s", "t", "timeVisible")
BRIDGE_POINTABLE_DROP = ("stabilizedTipPosition", "tipVelocity", "touchZone", "touchDistance", "timeVisible")
BRIDGE_FRAME_DROP = ("gestures", "interactionBox", "r", "s", "t", "currentFrameRate")


def url_for(base: str, version: int) -> str:
    return f"{base.rstrip('/')}/v{version}.json"


@dataclass(frozen=True)
class Profile:
    """How one kind of Leap WebSocket server behaves."""

    name: str
    versions: tuple[int, ...]  # protocol versions it accepts at /vN.json
    service_version: str | None  # sent in the version message (None: the bridge sends only "version")
    gestures: bool  # sends `gestures` when the client enables them
    interaction_box: bool
    device_events: bool  # sends {"event": {"type": "deviceEvent", ...}} after the version message (v >= 5)
    needs_focus: bool  # streams only to a client that said background or focused (the Leap service does)
    bridge: bool = False  # strips the fields the UltraleapTrackingWebSocket bridge does not send


# Service version strings are the last public build of each major line (as reported by those services'
# version messages); palmpick treats them as opaque strings.
PROFILES: dict[str, Profile] = {
    # Leap service 1.x: the leapjs of its day requested /v4.json and knew versions 1..4 only, so a v6
    # client has to fall back (close 1001 twice). leapjs backfills device events below v5: none sent.
    "v1": Profile("v1", (1, 2, 3, 4), "1.2.2+11000", True, True, True, True),
    "v2": Profile("v2", (1, 2, 3, 4, 5, 6), "2.3.1+31549", True, True, True, True),
    # Orion (3.x) and 4.x dropped the gesture recognisers but kept the v6 JSON protocol.
    "v3": Profile("v3", (1, 2, 3, 4, 5, 6), "3.2.1+45911", False, True, True, True),
    "v4": Profile("v4", (6,), "4.1.0+52211", False, True, True, True),
    "ultraleap": Profile("ultraleap", (6,), None, False, False, False, False, bridge=True),
}


def version_message(profile: Profile, version: int) -> dict[str, Any]:
    msg: dict[str, Any] = {"version": version}
    if profile.service_version is not None:
        msg["serviceVersion"] = profile.service_version
    return msg


def device_event(streaming: bool = True) -> dict[str, Any]:
    # The shape leapjs's Controller reads (lib/controller.js: deviceEvent -> deviceStreaming/deviceStopped)
    state = {"attached": True, "id": "LP00000000000", "streaming": streaming, "type": "peripheral"}
    return {"event": {"type": "deviceEvent", "state": state}}


def _objects(value: object) -> list[dict[str, Any]]:
    # a recording may hold broken frames (the fake serves them to test clients): strip what is there
    return [x for x in value if isinstance(x, dict)] if isinstance(value, list) else []


def frame_for(frame: dict[str, Any], profile: Profile, version: int, gestures_on: bool) -> dict[str, Any]:
    """A recorded frame as this server would send it at this protocol version."""
    out = copy.deepcopy(frame)
    if not (profile.gestures and gestures_on):
        out["gestures"] = []
    if not profile.interaction_box:
        out.pop("interactionBox", None)
    if profile.bridge:
        for k in BRIDGE_FRAME_DROP:
            out.pop(k, None)
        for h in _objects(out.get("hands")):
            for k in BRIDGE_HAND_DROP:
                h.pop(k, None)
        for p in _objects(out.get("pointables")):
            for k in BRIDGE_POINTABLE_DROP:
                p.pop(k, None)
    if version < 6:
        for h in _objects(out.get("hands")):
            for k in V6_HAND_FIELDS:
                h.pop(k, None)
        for p in _objects(out.get("pointables")):
            for k in V6_POINTABLE_FIELDS:
                p.pop(k, None)
    return out
