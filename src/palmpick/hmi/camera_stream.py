"""The robot's camera to the page outside viser's message queue and render loop.

Why not a viser image: viser's client applies a batch of messages that holds a scene update inside its 3D
render loop, and every main frame of a page without a GPU waits for the 3D view's software WebGL frame to
be read back (docs/interface.md, "Live to the eye"): an <img> or a viser image shows a new frame only at
the 3D view's frame rate. So the camera takes another way:

- the server: each new frame is one JPEG in one binary WebSocket message on `/palmpick/camera`, on viser's
  own port behind the same AccessPolicy (hmi/viser_gate.py: loopback bind, Origin, token), the newest
  frame only (a connection still sending gets the newest one when it is done, never a queue);
- the page: a script (`/palmpick/camera.js`, named in the page's head) hands the camera panel's <canvas>
  to a worker (`transferControlToOffscreen`); the worker holds the socket, decodes each JPEG
  (`createImageBitmap`) and draws it into the OffscreenCanvas, whose frames go to the compositor without
  the page's main thread. While it decodes one frame, only the newest of those that came meanwhile waits.

A canvas the page replaces (the panel folded and opened again) is adopted again and shown the last frame.
The worker calls `self.__palmpickShown(ctx, arrivedAt)` after each frame it drew, when that is a function:
the hook through which `palmpick bench interface` reads the frame stamps (benchmarks/interface.py).
"""

from __future__ import annotations

import asyncio
import logging
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np

log = logging.getLogger(__name__)

SOCKET_PATH = "/palmpick/camera"
PAGE_SCRIPT_PATH = "/palmpick/camera.js"
WORKER_PATH = "/palmpick/camera-worker.js"
CANVAS_ATTR = "data-palmpick-camera"


def canvas_html(width: int, height: int) -> str:
    """The camera panel's canvas (viser's HTML element); the page script hands it to the worker."""
    return (
        f'<canvas {CANVAS_ATTR} width="{width}" height="{height}" '
        'style="width:100%;height:auto;display:block;background:#000"></canvas>'
    )


PAGE_JS = f"""// palmpick: the robot camera's canvas, drawn by a worker (hmi/camera_stream.py)
(() => {{
  if (typeof Worker === "undefined" || !HTMLCanvasElement.prototype.transferControlToOffscreen) return;
  const worker = new Worker("{WORKER_PATH}");
  const scheme = location.protocol === "https:" ? "wss:" : "ws:";
  worker.postMessage({{ url: scheme + "//" + location.host + "{SOCKET_PATH}" }});
  window.__palmpickCameraWorker = worker;
  const adopt = (el) => {{
    if (el.__palmpickAdopted) return;
    el.__palmpickAdopted = true;
    const canvas = el.transferControlToOffscreen();
    worker.postMessage({{ canvas }}, [canvas]);
  }};
  const scan = () => document.querySelectorAll("canvas[{CANVAS_ATTR}]").forEach(adopt);
  new MutationObserver(scan).observe(document.documentElement, {{ subtree: true, childList: true }});
  scan();
}})();
"""

WORKER_JS = """// palmpick: the robot camera's socket, decoder and canvas, off the page's main thread
let ctx = null, url = null, last = null, next = null, busy = false;
self.__palmpickCameraFailed = 0;
function draw(bitmap) {
  if (ctx === null) return false;
  const c = ctx.canvas;
  if (c.width !== bitmap.width || c.height !== bitmap.height) {
    c.width = bitmap.width;
    c.height = bitmap.height;
  }
  ctx.drawImage(bitmap, 0, 0);
  return true;
}
async function pump() {
  if (busy) return;
  busy = true;
  while (next !== null) {
    const frame = next;
    next = null;  // a frame that comes while this one decodes replaces any other waiting: the newest only
    try {
      const bitmap = await createImageBitmap(frame.blob);
      if (last !== null) last.close();
      last = bitmap;
      if (draw(bitmap) && typeof self.__palmpickShown === "function") self.__palmpickShown(ctx, frame.arrived);
    } catch (err) {
      self.__palmpickCameraFailed++;
    }
  }
  busy = false;
}
function connect() {
  const ws = new WebSocket(url);
  ws.binaryType = "blob";
  ws.onmessage = (m) => {
    next = { blob: m.data, arrived: performance.now() };
    pump();
  };
  ws.onclose = () => setTimeout(connect, 1000);  // the server restarted, or refused: try again, slowly
}
self.onmessage = (e) => {
  if (e.data.canvas) {
    ctx = e.data.canvas.getContext("2d", { alpha: false });
    if (last !== null) draw(last);
  }
  if (e.data.url && url === null) {
    url = e.data.url;
    connect();
  }
};
"""


@dataclass(frozen=True)
class _Frame:
    payload: bytes


class CameraStream:
    """The newest JPEG for every page connected on SOCKET_PATH; `publish` is called from any thread, the
    connections are served in viser's event loop (`handle`)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._latest: _Frame | None = None
        self._waiters: set[tuple[asyncio.AbstractEventLoop, asyncio.Event]] = set()
        self.frames_published = 0

    def mount(self, mounts: Any) -> CameraStream:  # hmi/viser_gate.Mounts
        """Serve the socket, the page script (named in the page's head) and the worker on mounts' port."""
        mounts.sockets[SOCKET_PATH] = self.handle
        mounts.files[PAGE_SCRIPT_PATH] = ("text/javascript", PAGE_JS.encode())
        mounts.files[WORKER_PATH] = ("text/javascript", WORKER_JS.encode())
        if PAGE_SCRIPT_PATH not in mounts.head_scripts:
            mounts.head_scripts.append(PAGE_SCRIPT_PATH)
        return self

    @property
    def connections(self) -> int:
        with self._lock:
            return len(self._waiters)

    def publish(self, jpeg: bytes) -> None:
        frame = _Frame(bytes(jpeg))
        with self._lock:
            self._latest = frame
            self.frames_published += 1
            waiters = list(self._waiters)
        for loop, event in waiters:
            try:
                loop.call_soon_threadsafe(event.set)
            except RuntimeError:  # the server's loop is closed: that connection is gone with it
                pass

    async def handle(self, connection: Any) -> None:  # a websockets ServerConnection
        """Send each newest frame until the page goes; a frame sent is never sent twice."""
        import websockets

        loop = asyncio.get_running_loop()
        event = asyncio.Event()
        entry = (loop, event)
        with self._lock:
            self._waiters.add(entry)
            if self._latest is not None:
                event.set()  # a page that opens now sees the last frame at once
        closed = asyncio.ensure_future(connection.wait_closed())
        sent: _Frame | None = None
        try:
            while True:
                waiting = asyncio.ensure_future(event.wait())
                await asyncio.wait({waiting, closed}, return_when=asyncio.FIRST_COMPLETED)
                if closed.done():
                    waiting.cancel()
                    return
                event.clear()
                with self._lock:
                    frame = self._latest
                if frame is None or frame is sent:
                    continue
                await connection.send(frame.payload)
                sent = frame
        except websockets.ConnectionClosed:
            return
        finally:
            closed.cancel()
            with self._lock:
                self._waiters.discard(entry)


def encode_jpeg(image: np.ndarray, quality: int) -> bytes:
    """An RGB uint8 image as JPEG bytes (OpenCV when installed, else imageio: viser's encoder)."""
    from viser._image_encoding import cv2_imencode_with_fallback

    return cv2_imencode_with_fallback("jpeg", np.ascontiguousarray(image), quality, "rgb")
