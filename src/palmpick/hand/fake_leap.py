"""A Leap service on loopback that plays a recording: `palmpick fake-leap FILE`.

It speaks the real WebSocket protocol (palmpick.hand.wire): `/vN.json`, a close with 1001 for a version
its profile does not serve (so leapjs and palmpick fall back), the version message first, a device event,
then the recording's frames at their recorded pace (device timestamps), for every client from the start.
Frames flow only once the client says `background` or `focused` (the Leap service's rule; the Ultraleap
bridge streams regardless); gestures only after `enableGestures`. At the end of the recording the
service goes on as a real one does when the hand has left: frames with no hands at the recording's rate,
ids and timestamps going on (`after_end="empty"`, the default), or it falls silent with the connection
open (`"silent"`); with loop, the recording starts again with timestamps and ids that keep increasing.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import math
import threading
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from http import HTTPStatus
from pathlib import Path
from typing import Any

from websockets.asyncio.server import Server, ServerConnection, serve
from websockets.exceptions import ConnectionClosed

from palmpick.hand.sources.formats import BadItem, iter_messages
from palmpick.hand.wire import (
    CLOSE_UNSUPPORTED,
    PATH_RE,
    PROFILES,
    Profile,
    device_event,
    frame_for,
    version_message,
)

log = logging.getLogger(__name__)

AFTER_END = ("empty", "silent")
EMPTY_RATE_HZ = (10.0, 200.0)  # the rate of the no-hand frames: the recording's, within what a Leap does

# A recording's clock may jump (a corrupt timestamp, a paused service): never wait longer than this for
# one frame, and pace on from the jump.
MAX_WAIT_S = 5.0


def load_frames(path: str | Path) -> list[dict[str, Any]]:
    """The frame messages of a recording, as recorded (version and event lines are the server's own).

    `synthetic` or `synthetic:SEED` (when no such file exists) is a session of the synthetic operator
    (palmpick.hand.sources.synthetic.script) as Leap v6 JSON frames.
    """
    text = str(path)
    if not Path(text).exists() and (text == "synthetic" or text.startswith("synthetic:")):
        from palmpick.hand.sources.synthetic.script import session
        from palmpick.record.leap_json import frame_to_leap_json

        seed = int(text.split(":", 1)[1]) if ":" in text else 0
        return [frame_to_leap_json(f) for f in session(seed)[0]]
    out = []
    for item in iter_messages(path):
        if isinstance(item, BadItem):
            log.warning("%s: skipping %s (%s)", item.where, item.reason, item.detail)
        elif "id" in item or "timestamp" in item:
            out.append(item)
    return out


@dataclass
class ClientState:
    path: str
    version: int | None = None
    received: list[Any] = field(default_factory=list)  # every message the client sent, parsed
    flags: dict[str, Any] = field(default_factory=dict)
    sent_frames: int = 0
    streaming: asyncio.Event = field(default_factory=asyncio.Event)


class FakeLeapService:
    def __init__(
        self,
        frames: Sequence[dict[str, Any] | str],
        profile: str = "v2",
        loop: bool = False,
        speed: float = 1.0,
        host: str = "127.0.0.1",
        port: int = 6437,
        max_wait_s: float = MAX_WAIT_S,
        after_end: str = "empty",
    ) -> None:
        if after_end not in AFTER_END:
            raise ValueError(f"after_end must be one of {AFTER_END}, got {after_end!r}")
        if profile not in PROFILES:
            raise ValueError(f"profile must be one of {sorted(PROFILES)}, got {profile!r}")
        if speed <= 0:
            raise ValueError("speed must be > 0")
        self.frames = list(frames)
        self.profile: Profile = PROFILES[profile]
        self.loop = loop
        self.speed = speed
        self.host = host
        self.port = port
        self.max_wait_s = max_wait_s
        self.after_end = after_end
        self.clients: list[ClientState] = []
        self._server: Server | None = None

    async def start(self) -> None:
        self._server = await serve(
            self._handler, self.host, self.port, process_request=self._check_path, close_timeout=1.0
        )
        self.port = self._server.sockets[0].getsockname()[1]
        log.info("fake Leap service (%s) on ws://%s:%d", self.profile.name, self.host, self.port)

    async def close(self) -> None:
        if self._server is not None:
            self._server.close()
            await self._server.wait_closed()

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def _check_path(self, connection: ServerConnection, request):  # noqa: ANN202 - websockets' hook
        if not PATH_RE.match(request.path):
            return connection.respond(HTTPStatus.NOT_FOUND, "The Leap service serves /vN.json\n")
        return None

    async def _handler(self, ws: ServerConnection) -> None:
        path = ws.request.path if ws.request is not None else ""
        state = ClientState(path=path)
        self.clients.append(state)
        match = PATH_RE.match(path)
        assert match is not None  # _check_path let only /vN.json through
        version = int(match[1])
        if version not in self.profile.versions:
            await ws.close(CLOSE_UNSUPPORTED, f"protocol v{version} not supported")
            return
        state.version = version
        if not self.profile.needs_focus:
            state.streaming.set()
        reader = asyncio.create_task(self._read(ws, state))
        try:
            await ws.send(json.dumps(version_message(self.profile, version)))
            if self.profile.device_events and version >= 5:
                await ws.send(json.dumps(device_event(True)))
            await self._play(ws, state, version)
            await ws.wait_closed()  # the connection stays open at the end of the recording
        except ConnectionClosed:
            pass
        finally:
            reader.cancel()

    async def _read(self, ws: ServerConnection, state: ClientState) -> None:
        with contextlib.suppress(ConnectionClosed):
            async for raw in ws:
                try:
                    msg = json.loads(raw)
                except (json.JSONDecodeError, TypeError):
                    log.info("client sent non-JSON %r", raw[:40])
                    continue
                state.received.append(msg)
                if isinstance(msg, dict):
                    state.flags.update({k: v for k, v in msg.items() if isinstance(v, bool)})
                if (
                    state.flags.get("background")
                    or state.flags.get("focused")
                    or not self.profile.needs_focus
                ):
                    state.streaming.set()
                else:
                    state.streaming.clear()

    async def _play(self, ws: ServerConnection, state: ClientState, version: int) -> None:
        loop = asyncio.get_running_loop()
        lap_ts = lap_id = 0
        while True:
            t0 = None
            ts0 = 0
            last_ts = last_id = 0
            for item in self.frames:
                if isinstance(item, str):  # a raw message (tests send garbage this way)
                    await ws.send(item)
                    continue
                ts = item.get("timestamp")
                good = isinstance(ts, int | float) and not isinstance(ts, bool) and math.isfinite(ts)
                ts = ts if good else None
                if not state.streaming.is_set():
                    await state.streaming.wait()
                    t0 = None  # the pace restarts when streaming (re)starts
                if ts is not None:
                    if t0 is None or ts < last_ts or (ts - last_ts) / 1e6 > self.max_wait_s:
                        t0, ts0 = loop.time(), ts  # start, or a clock that jumps: pace from here
                    wait = t0 + (ts - ts0) / 1e6 / self.speed - loop.time()
                    if wait > 0:
                        await asyncio.sleep(wait)
                    last_ts = ts
                msg = frame_for(item, self.profile, version, bool(state.flags.get("enableGestures")))
                if lap_ts and ts is not None:
                    msg["timestamp"] = int(ts + lap_ts)
                    if isinstance(msg.get("id"), int):
                        msg["id"] += lap_id
                if isinstance(item.get("id"), int):
                    last_id = item["id"]
                await ws.send(json.dumps(msg))
                state.sent_frames += 1
            if not self.frames:
                return
            if not self.loop:
                if self.after_end == "empty":
                    await self._play_empty(ws, state, version)
                return
            first = next((f for f in self.frames if isinstance(f, dict)), {})
            span_ts = last_ts - first.get("timestamp", 0) if isinstance(first.get("timestamp"), int) else 0
            span_id = last_id - first.get("id", 0) if isinstance(first.get("id"), int) else 0
            lap_ts += span_ts + 9000  # one ~110 Hz frame interval between laps
            lap_id += span_id + 1

    async def _play_empty(self, ws: ServerConnection, state: ClientState, version: int) -> None:
        """The hand has left: frames with no hands, ids and timestamps going on, until the client leaves."""
        dicts = [f for f in self.frames if isinstance(f, dict)]
        if not dicts:
            return
        last = dicts[-1]
        ts = last.get("timestamp")
        fid = last.get("id")
        rate = _recorded_rate(dicts)
        ts = int(ts) if isinstance(ts, int | float) and not isinstance(ts, bool) and math.isfinite(ts) else 0
        fid = fid if isinstance(fid, int) and not isinstance(fid, bool) else 0
        template = {k: v for k, v in last.items() if k in ("interactionBox", "currentFrameRate", "devices")}
        loop = asyncio.get_running_loop()
        t_next = loop.time()
        while True:
            if not state.streaming.is_set():
                await state.streaming.wait()
                t_next = loop.time()
            t_next += 1.0 / (rate * self.speed)
            await asyncio.sleep(max(0.0, t_next - loop.time()))
            ts += int(1e6 / rate)
            fid += 1
            item = {**template, "id": fid, "timestamp": ts, "hands": [], "pointables": [], "gestures": []}
            await ws.send(json.dumps(frame_for(item, self.profile, version, False)))
            state.sent_frames += 1


def _recorded_rate(frames: list[dict[str, Any]]) -> float:
    """Frames per second of the recording from its device timestamps (60 when it cannot tell)."""
    ts = [f["timestamp"] for f in frames if isinstance(f.get("timestamp"), int | float)]
    span = (ts[-1] - ts[0]) / 1e6 if len(ts) > 1 else 0.0
    rate = (len(ts) - 1) / span if span > 0 else 60.0
    return min(max(rate, EMPTY_RATE_HZ[0]), EMPTY_RATE_HZ[1])


@contextlib.contextmanager
def running(service: FakeLeapService) -> Iterator[FakeLeapService]:
    """Run the service on its own event loop in a thread (for tests and synchronous callers)."""
    loop = asyncio.new_event_loop()
    ready = threading.Event()
    error: list[BaseException] = []

    def main() -> None:
        asyncio.set_event_loop(loop)
        try:
            loop.run_until_complete(service.start())
        except BaseException as exc:  # noqa: BLE001 - handed to the caller's thread
            error.append(exc)
            ready.set()
            return
        ready.set()
        loop.run_forever()
        loop.run_until_complete(service.close())
        pending = [t for t in asyncio.all_tasks(loop) if not t.done()]
        for t in pending:
            t.cancel()
        if pending:
            loop.run_until_complete(asyncio.gather(*pending, return_exceptions=True))
        loop.close()

    thread = threading.Thread(target=main, name="fake-leap", daemon=True)
    thread.start()
    ready.wait()
    if error:
        raise error[0]
    try:
        yield service
    finally:
        loop.call_soon_threadsafe(loop.stop)
        thread.join(timeout=5)
