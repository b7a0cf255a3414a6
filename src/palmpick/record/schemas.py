"""JSON Schemas of the recorded topics, so Foxglove (and any MCAP reader) can name and plot the fields.

Messages are written with message encoding "json" and schema encoding "jsonschema", the pairing
Foxglove reads without plugins. The schemas describe, they do not restrict: a loop that adds a key to
a payload still records (additionalProperties stays open).
"""

from __future__ import annotations

import json
from typing import Any

from palmpick.control.events import TOPICS

_VEC3 = {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}
_JOINTS = {"type": "array", "items": {"type": "number"}, "minItems": 4, "maxItems": 4}

# Fields we know each topic to carry (the units of docs/architecture.md). Unknown topics get a bare object schema.
_FIELDS: dict[str, dict[str, Any]] = {
    "hand/raw": {
        "palm": _VEC3,
        "side": {"type": ["string", "null"]},
        "confidence": {"type": ["number", "null"]},
        "fingers": {"type": "array"},
    },
    "hand/filtered": {"palm": _VEC3},
    "target": {"target_m": _VEC3, "clamped": {"type": "array"}, "reachable": {"type": "boolean"}},
    "joints/command": {"joints_deg": _JOINTS, "speed_deg_s": {"type": "number"}},
    "joints/state": {"joints_deg": _JOINTS, "pick_phase": {"type": "string"}},
    "joints/ack": {"seq": {"type": "integer"}, "response_ms": {"type": "number"}, "joints_deg": _JOINTS},
    "serial/tx": {"line": {"type": "string"}},
    "serial/rx": {"line": {"type": "string"}},
    "tap": {"fingers": {"type": "array"}},
    "pick": {},
    "mode": {"mode": {"type": "string"}, "collaborative": {"type": "boolean"}},
    "safety": {"reason": {"type": "string"}},
    "assist": {
        "mode": {"enum": ["off", "snap", "auto"]},
        "level": {"type": "number"},
        "phase": {"enum": ["idle", "intent", "confirmed", "cancelled"]},
        "fruit": {"type": ["integer", "null"]},
        "fruit_m": {"type": ["array", "null"], "items": {"type": "number"}},
        "confidence": {"type": "number"},
        "reason": {"type": "string"},
    },
    "connection": {
        "event": {"enum": ["connected", "disconnected", "lost"]},
        "robot": {"type": ["string", "null"]},
        "name": {"type": ["string", "null"]},
    },
}


def schema_for(topic: str) -> bytes:
    """The JSON Schema (as bytes) of one topic's messages."""
    schema: dict[str, Any] = {
        "title": f"palmpick/{topic}",
        "description": TOPICS.get(topic, "palmpick event"),
        "type": "object",
        "properties": _FIELDS.get(topic, {}),
        "additionalProperties": True,
    }
    return json.dumps(schema, sort_keys=True).encode()
