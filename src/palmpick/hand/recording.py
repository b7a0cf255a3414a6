"""Recording what a live source sends: JSONL of WebSocket messages, the format replay reads back.

Each line is one message exactly as the service sent it (the version message first, then frames and
device events), so a recording keeps everything, bad frames included: replay drops and counts those
just as the live source did. A message with a line break (pretty-printed JSON) is re-encoded onto one
line; a message that is not JSON is written as a JSON string, so the file stays valid JSONL and
replay counts that line as not a frame object.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import IO

log = logging.getLogger(__name__)


class JsonlRecorder:
    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh: IO[str] | None = self.path.open("w", encoding="utf-8")
        self.messages = 0

    def write(self, message: str) -> None:
        if self._fh is None:
            raise ValueError(f"recorder for {self.path} is closed")
        line = message.strip()
        if "\n" in line or "\r" in line:
            try:
                line = json.dumps(json.loads(line), separators=(",", ":"))
            except json.JSONDecodeError:
                line = json.dumps(message)
        elif not line.startswith(("{", "[")):
            line = json.dumps(message)
        self._fh.write(line + "\n")
        self.messages += 1
        if self.messages % 100 == 0:
            self._fh.flush()  # a crash loses at most ~1 s of a 110 Hz stream

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def __enter__(self) -> JsonlRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
