"""Recording formats -> the Leap JSON messages they hold, one dict (or bad item) at a time.

Formats (../shared/data/leap/README.md, docs/hand-input.md "Sources"):
- JSONL of WebSocket messages (what `palmpick record` writes): a `{"version": N}` line, then frames and
  `{"event": ...}` messages; a line that is not JSON is passed on as BadItem so it is counted.
- leapjs-playback containers `{"metadata", "frames"}`: formatVersion 0.1/1 hold frames as sent; the packed
  formatVersion 2 holds a key layout in frames[0] and positional arrays after it.
- The raw `.lz` files: LZ-string, base64 (LZString.decompressFromBase64) of such a container.
- A plain JSON array of frames (jaanga-gestification).
"""

from __future__ import annotations

import json
import logging
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from palmpick.errors import PalmpickError
from palmpick.hand.sources.lz import LZError, decompress_from_base64

log = logging.getLogger(__name__)


class RecordingError(PalmpickError):
    """A file that is not a recording palmpick can read (the whole file, not one frame)."""


@dataclass(frozen=True)
class BadItem:
    """An item of a recording that is not a JSON object (bad JSON line, a number in a frame list...)."""

    where: str
    reason: str
    detail: str


def unpack_frame(layout: list[Any], packed: object) -> dict[str, Any]:
    """One formatVersion 2 frame (positional array) -> the frame dict it was packed from.

    Layout entries: a key name, {name: [[keys]]} (a list of packed objects) or {name: [keys]} (one packed
    object): the three shapes leapjs-playback's packed recordings use.
    """
    if not isinstance(packed, list) or len(packed) != len(layout):
        raise ValueError(
            f"packed frame has {len(packed) if isinstance(packed, list) else '?'} entries, "
            f"layout {len(layout)}"
        )
    out: dict[str, Any] = {}
    for spec, value in zip(layout, packed, strict=True):
        if isinstance(spec, str):
            out[spec] = value
            continue
        if not isinstance(spec, dict) or len(spec) != 1:
            raise ValueError(f"bad layout entry {spec!r:.60}")
        ((name, keys),) = spec.items()
        if isinstance(keys, list) and len(keys) == 1 and isinstance(keys[0], list):
            sub = keys[0]
            if not isinstance(value, list):
                raise ValueError(f"{name}: expected a list of packed objects")
            items = []
            for item in value:
                if not isinstance(item, list) or len(item) != len(sub):
                    raise ValueError(f"{name}: packed object of the wrong length")
                items.append(dict(zip(sub, item, strict=True)))
            out[name] = items
        elif isinstance(keys, list) and all(isinstance(k, str) for k in keys):
            if not isinstance(value, list) or len(value) != len(keys):
                raise ValueError(f"{name}: packed object of the wrong length")
            out[name] = dict(zip(keys, value, strict=True))
        else:
            raise ValueError(f"bad layout entry for {name}")
    return out


def decode_lz(text: str) -> str:
    try:
        out = decompress_from_base64(text)
    except LZError as exc:
        raise RecordingError(f"not LZ-string base64 data (leapjs-playback .lz): {exc}") from exc
    if not out:
        raise RecordingError("empty LZ-string data (leapjs-playback .lz)")
    return out


def _iter_container(doc: object, name: str) -> Iterator[dict[str, Any] | BadItem]:
    if isinstance(doc, list):
        frames, version = doc, None
    elif isinstance(doc, dict) and isinstance(doc.get("frames"), list):
        frames = doc["frames"]
        meta = doc.get("metadata") or {}
        version = meta.get("formatVersion") if isinstance(meta, dict) else None
    else:
        raise RecordingError(f"{name}: neither a JSON array of frames nor a {{metadata, frames}} container")
    packed = version == 2 or (
        frames and isinstance(frames[0], list) and all(isinstance(k, str | dict) for k in frames[0])
    )
    if packed:
        if not frames or not isinstance(frames[0], list):
            raise RecordingError(f"{name}: packed formatVersion 2 without a key layout in frames[0]")
        layout = frames[0]
        for i, item in enumerate(frames[1:], start=1):
            try:
                yield unpack_frame(layout, item)
            except ValueError as exc:
                yield BadItem(f"{name} frames[{i}]", "packed_layout", str(exc))
        return
    for i, item in enumerate(frames):
        yield (
            item if isinstance(item, dict) else BadItem(f"{name} frames[{i}]", "not_object", repr(item)[:60])
        )


def _iter_jsonl(lines: Iterator[str], name: str) -> Iterator[dict[str, Any] | BadItem]:
    for n, line in enumerate(lines, start=1):
        line = line.strip()
        if not line:
            continue
        try:
            obj = json.loads(line)
        except json.JSONDecodeError as exc:
            yield BadItem(f"{name}:{n}", "json", str(exc))
            continue
        yield obj if isinstance(obj, dict) else BadItem(f"{name}:{n}", "not_object", line[:60])


def iter_messages(path: str | Path) -> Iterator[dict[str, Any] | BadItem]:
    """Every message of a recording, in order: frame dicts, version/event dicts, BadItems."""
    p = Path(path)
    if not p.is_file():
        raise RecordingError(f"no such recording: {p}")
    name = p.name
    if p.suffix == ".mcap":  # palmpick's own sessions: their raw frames, read by palmpick.record
        from palmpick.record.mcap_reader import SessionFileError, iter_leap_messages

        try:
            yield from iter_leap_messages(p)
        except SessionFileError as exc:
            raise RecordingError(str(exc)) from exc
        return
    if name.endswith(".jsonl"):
        with p.open(encoding="utf-8", errors="replace") as fh:
            yield from _iter_jsonl(fh, name)
        return
    text = p.read_text(encoding="utf-8", errors="replace")
    if name.endswith(".lz"):
        text = decode_lz(text)
    head = text.lstrip()[:1]
    if head not in ("{", "["):
        raise RecordingError(f"{name}: not JSON (starts with {text[:20]!r})")
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        # A file of one JSON object per line that was not named .jsonl
        if head == "{":
            yield from _iter_jsonl(iter(text.splitlines()), name)
            return
        raise RecordingError(f"{name}: invalid JSON ({exc})") from exc
    if isinstance(doc, dict) and "metadata" in doc and not isinstance(doc.get("frames"), list):
        raise RecordingError(f"{name}: a leapjs-playback container without a frames list")
    if isinstance(doc, dict) and "frames" not in doc:
        yield from _iter_jsonl(iter(text.splitlines()), name)  # a one-line JSONL
        return
    yield from _iter_container(doc, name)


def recording_metadata(path: str | Path) -> dict[str, Any]:
    """The container's metadata (formatVersion, protocolVersion, serviceVersion...) or {} for others."""
    p = Path(path)
    if p.suffix not in (".json", ".lz"):
        return {}
    text = p.read_text(encoding="utf-8", errors="replace")
    if p.name.endswith(".lz"):
        text = decode_lz(text)
    try:
        doc = json.loads(text)
    except json.JSONDecodeError:
        return {}
    meta = doc.get("metadata") if isinstance(doc, dict) else None
    return dict(meta) if isinstance(meta, dict) else {}
