"""Hand input speed: LZ-string decoding against the `lzstring` package, frame parsing against bare
json.loads, the synthetic operator's frame rate, and the WebSocket loopback latency from a server's send
to the HandFrame leaving LeapWebSocketSource. Measured here, never asserted in tests."""

from __future__ import annotations

import asyncio
import json
import statistics
import threading
import time
from pathlib import Path
from typing import Any

from palmpick.hand.intake import FrameIntake
from palmpick.hand.sources.formats import iter_messages
from palmpick.hand.sources.lz import decompress_from_base64


def _lz(data: Path, repeat: int) -> dict[str, Any]:
    import lzstring

    files = sorted(data.rglob("*.lz"))
    mb = sum(p.stat().st_size for p in files) / 1e6
    texts = [p.read_text() for p in files]
    t = time.perf_counter()
    for _ in range(repeat):
        ours = [decompress_from_base64(x) for x in texts]
    t_ours = (time.perf_counter() - t) / repeat
    t = time.perf_counter()
    peer = [lzstring.LZString().decompressFromBase64(x) for x in texts]
    t_peer = time.perf_counter() - t
    return {
        "files": len(files),
        "mb": round(mb, 2),
        "palmpick_s_per_mb": round(t_ours / mb, 4),
        "lzstring_s_per_mb": round(t_peer / mb, 4),
        "speedup": round(t_peer / t_ours, 1),
        "identical": ours == peer,
    }


def _parse(data: Path) -> dict[str, Any]:
    out = {}
    for label, rel in (
        ("v6_two_hands", "leapjs-playback/decoded/three-claps.json"),
        ("v1_inferred_fingers", "jaanga-gestification/leapmotion-01.json"),
    ):
        msgs = [m for m in iter_messages(data / rel) if isinstance(m, dict)]
        texts = [json.dumps(m) for m in msgs]
        t = time.perf_counter()
        for s in texts:
            json.loads(s)
        t_json = time.perf_counter() - t
        intake = FrameIntake()
        t = time.perf_counter()
        for s in texts:
            intake.accept(json.loads(s))
        t_all = time.perf_counter() - t
        out[label] = {
            "frames": len(texts),
            "json_loads_us": round(t_json / len(texts) * 1e6, 1),
            "loads_parse_check_us": round(t_all / len(texts) * 1e6, 1),
        }
    return out


def _synthetic(seconds: float) -> dict[str, Any]:
    from palmpick.hand.sources.synthetic import SyntheticOperator

    op = SyntheticOperator(0)
    t = time.perf_counter()
    n = sum(1 for _ in op.dwell(seconds))
    dt = time.perf_counter() - t
    return {"frames": n, "us_per_frame": round(dt / n * 1e6, 1), "x_realtime": round(seconds / dt, 1)}


def _ws_latency(data: Path, n: int) -> dict[str, Any]:
    from websockets.asyncio.server import serve

    from palmpick.hand.sources.leap_ws import LeapWebSocketSource

    frames = [
        m for m in iter_messages(data / "leapjs-playback/decoded/three-claps.json") if isinstance(m, dict)
    ]
    sent: dict[int, float] = {}
    port: list[int] = []
    ready = threading.Event()
    stop = threading.Event()

    async def handler(ws) -> None:  # noqa: ANN001
        await ws.send(json.dumps({"version": 6, "serviceVersion": "bench"}))
        await ws.recv()  # {"background": true}
        for i in range(n):
            f = dict(frames[i % len(frames)], id=i + 1, timestamp=1_000_000 + i * 9000)
            text = json.dumps(f)
            sent[i + 1] = time.perf_counter()
            await ws.send(text)
            await asyncio.sleep(1 / 110)  # the Leap's rate
        await ws.wait_closed()

    async def main() -> None:
        async with serve(handler, "127.0.0.1", 0) as server:
            port.append(server.sockets[0].getsockname()[1])
            ready.set()
            while not stop.is_set():
                await asyncio.sleep(0.05)

    th = threading.Thread(target=lambda: asyncio.run(main()), daemon=True)
    th.start()
    ready.wait()
    src = LeapWebSocketSource(f"ws://127.0.0.1:{port[0]}")
    lat = []
    for frame in src:
        lat.append((time.perf_counter() - sent[frame.frame_id]) * 1e3)
        if len(lat) >= n:
            break
    src.close()
    stop.set()
    th.join(timeout=5)
    lat.sort()
    return {
        "frames": len(lat),
        "p50_ms": round(statistics.median(lat), 3),
        "p99_ms": round(lat[int(0.99 * (len(lat) - 1))], 3),
        "dropped": src.stats.dropped,
        "overruns": src.overruns,
    }


def run(data: Path, quick: bool = False) -> dict[str, Any]:
    return {
        "lz": _lz(data, repeat=1 if quick else 3),
        "parse": _parse(data),
        "synthetic": _synthetic(2.0 if quick else 20.0),
        "ws_loopback": _ws_latency(data, 200 if quick else 1100),
    }
