"""The Leap WebSocket source: HandFrames from a Leap service v1-v4 or the UltraleapTrackingWebSocket bridge.

The handshake is leapjs's (palmpick.hand.wire): connect to `/v6.json`; a close with code 1001 before the
version message means "not this version", so retry with N-1 down to 1; after `{"version": N}` send
`{"background": true}` (frames flow without window focus) and, if asked, `{"enableGestures": true}`;
protocol v1/v2 services also want a `{"heartbeat": true}` now and then. A lost connection is retried
after `reconnect_s` (doubling up to 8x); connection changes and the service's device events are reported
to `on_event`. Every message passes FrameIntake: a bad frame is dropped and counted, never raised.

If no service answers the first connection within `connect_timeout_s`, DeviceNotFound names the URL:
palmpick never falls back to a fake hand by itself.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import queue
import re
import threading
from collections.abc import AsyncIterator, Callable, Iterator
from typing import Any

from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed, InvalidHandshake, InvalidURI

from palmpick.errors import DeviceNotFound
from palmpick.hand.frame import HandFrame
from palmpick.hand.intake import FrameIntake, FrameStats
from palmpick.hand.wire import CLOSE_UNSUPPORTED, url_for

log = logging.getLogger(__name__)

EventCallback = Callable[[dict[str, Any]], None]
MessageCallback = Callable[[str], None]
HEARTBEAT_S = 0.5
MAX_MESSAGE = 4 * 1024 * 1024  # a two-hand v6 frame is ~10 kB
CLOSE_TIMEOUT_S = 1.0  # bound the closing handshake: a source being stopped must not hang its caller


class LeapWebSocketSource:
    name = "leap"

    def __init__(
        self,
        url: str = "ws://127.0.0.1:6437",
        version: int = 6,
        background: bool = True,
        gestures: bool = False,
        reconnect: bool = True,
        reconnect_s: float = 1.0,
        connect_timeout_s: float = 3.0,
        on_event: EventCallback | None = None,
        on_message: MessageCallback | None = None,
    ) -> None:
        m = re.search(r"/v(\d+)\.json$", url)
        if m:  # a full leapjs URL: its version is where to start
            url, version = url[: m.start()], min(int(m[1]), 6)
        self.url = url.rstrip("/")
        if not 1 <= version <= 6:
            raise ValueError("version must be 1..6")
        self.start_version = version
        self.background = background
        self.gestures = gestures
        self.reconnect = reconnect
        self.reconnect_s = reconnect_s
        self.connect_timeout_s = connect_timeout_s
        self.on_event = on_event
        self.on_message = on_message
        self.stats = FrameStats()
        self.intake = FrameIntake(self.stats, source=url)
        self.version: int | None = None  # the protocol version the service accepted
        self.service_version: str | None = None
        self.connections = 0
        self.overruns = 0  # frames discarded because the consumer fell behind (live data: newest wins)
        self._closed = False
        self._thread_loop: asyncio.AbstractEventLoop | None = None

    # -- events -------------------------------------------------------------------------------------
    def _event(self, event: dict[str, Any]) -> None:
        log.info("leap: %s", event)
        if self.on_event is not None:
            self.on_event(event)

    # -- async core ---------------------------------------------------------------------------------
    async def messages(self) -> AsyncIterator[str]:
        """Raw text messages of the stream (version, events, frames), across reconnections."""
        version = self.start_version
        delay = self.reconnect_s
        ever_connected = False
        deadline = asyncio.get_running_loop().time() + self.connect_timeout_s
        while not self._closed:
            url = url_for(self.url, version)
            verified = False
            failure: BaseException | None = None
            try:
                async with connect(
                    url,
                    max_size=MAX_MESSAGE,
                    open_timeout=self.connect_timeout_s,
                    close_timeout=CLOSE_TIMEOUT_S,
                ) as ws:
                    first = await ws.recv()
                    header = json.loads(first)
                    if not isinstance(header, dict) or not isinstance(header.get("version"), int):
                        raise ValueError(f"first message is not a version message: {str(first)[:80]}")
                    verified = ever_connected = True
                    self.connections += 1
                    delay = self.reconnect_s
                    self.version, self.service_version = header["version"], header.get("serviceVersion")
                    self.intake.version = self.version
                    if self.connections > 1:
                        self.intake.restart()  # a restarted service's clock starts again
                    self._event(
                        {
                            "type": "connected",
                            "url": url,
                            "version": self.version,
                            "serviceVersion": self.service_version,
                        }
                    )
                    yield first if isinstance(first, str) else first.decode()
                    # leapjs's order: gestures first, so no frame streams before the service knows
                    if self.gestures:
                        await ws.send(json.dumps({"enableGestures": True}))
                    if self.background:
                        await ws.send(json.dumps({"background": True}))
                    beat = asyncio.create_task(self._heartbeat(ws)) if self.version <= 2 else None
                    try:
                        async for raw in ws:
                            yield raw if isinstance(raw, str) else raw.decode("utf-8", "replace")
                    finally:
                        if beat is not None:
                            beat.cancel()
                    self._event({"type": "disconnected", "code": ws.close_code})
            except ConnectionClosed as exc:
                code = exc.rcvd.code if exc.rcvd is not None else None
                if code == CLOSE_UNSUPPORTED and not verified and version > 1:
                    self._event({"type": "version_refused", "version": version})
                    version -= 1
                    continue
                if verified:
                    self._event({"type": "disconnected", "code": code})
                else:
                    failure = exc
            except (OSError, InvalidHandshake, TimeoutError, ValueError, InvalidURI) as exc:
                if isinstance(exc, InvalidURI):
                    raise DeviceNotFound(f"bad Leap service URL {self.url!r}: {exc}") from exc
                failure = exc
                if ever_connected:
                    self._event({"type": "connect_failed", "url": url, "error": str(exc)[:120]})
            if not ever_connected and failure is not None and asyncio.get_running_loop().time() >= deadline:
                raise DeviceNotFound(
                    f"no Leap service at {url} ({failure}); start the Leap service or the "
                    "UltraleapTrackingWebSocket bridge, or `palmpick fake-leap FILE` for a recording"
                ) from failure
            if not self.reconnect or self._closed:
                return
            if not ever_connected:
                await asyncio.sleep(min(0.2, self.reconnect_s))
                continue
            await asyncio.sleep(delay)
            delay = min(delay * 2, 8 * self.reconnect_s)

    async def _heartbeat(self, ws) -> None:  # noqa: ANN001
        while True:
            await asyncio.sleep(HEARTBEAT_S)
            await ws.send(json.dumps({"heartbeat": True}))

    def _handle(self, raw: str) -> HandFrame | None:
        if self.on_message is not None:
            self.on_message(raw)
        try:
            obj = json.loads(raw)
        except json.JSONDecodeError as exc:
            self.intake.drop("json", f"message: {exc}")
            return None
        before = len(self.intake.events)
        frame = self.intake.accept(obj)
        for ev in self.intake.events[before:]:
            self._event(ev if isinstance(ev, dict) else {"type": "event", "value": ev})
        return frame

    async def aframes(self) -> AsyncIterator[HandFrame]:
        async for raw in self.messages():
            frame = self._handle(raw)
            if frame is not None:
                yield frame

    # -- synchronous use: the loop runs in a thread, frames come through a queue --------------------
    def __iter__(self) -> Iterator[HandFrame]:
        q: queue.Queue = queue.Queue(maxsize=256)
        done = object()
        loop = asyncio.new_event_loop()
        self._thread_loop = loop

        async def pump() -> None:
            try:
                async for frame in self.aframes():
                    while True:  # never block the loop: a slow consumer loses the oldest frame
                        try:
                            q.put_nowait(frame)
                            break
                        except queue.Full:
                            with contextlib.suppress(queue.Empty):
                                q.get_nowait()
                                self.overruns += 1
            except BaseException as exc:  # noqa: BLE001 - re-raised in the consumer's thread
                q.put(exc)
            finally:
                q.put(done)

        def main() -> None:
            asyncio.set_event_loop(loop)
            task = loop.create_task(pump())
            self._task = task
            with contextlib.suppress(asyncio.CancelledError):
                loop.run_until_complete(task)
            _finish(loop)

        thread = threading.Thread(target=main, name="leap-ws", daemon=True)
        thread.start()
        try:
            while True:
                item = q.get()
                if item is done:
                    return
                if isinstance(item, BaseException):
                    if isinstance(item, asyncio.CancelledError):
                        return
                    raise item
                yield item
        finally:
            self.close()
            thread.join(timeout=5)

    def close(self) -> None:
        self._closed = True
        loop = self._thread_loop
        task = getattr(self, "_task", None)
        if loop is not None and task is not None and not loop.is_closed():
            loop.call_soon_threadsafe(task.cancel)


def _finish(loop: asyncio.AbstractEventLoop) -> None:
    """Cancel what the connection left running (keepalive pings) and close the loop cleanly."""
    pending = [t for t in asyncio.all_tasks(loop) if not t.done()]
    for t in pending:
        t.cancel()
    if pending:
        loop.run_until_complete(asyncio.gather(*pending, return_exceptions=True))
    loop.close()
