"""Hand input speed: LZ-string decoding against the `lzstring` package, frame parsing against bare
json.loads, the synthetic operator's frame rate, and the WebSocket loopback latency from a server's send
to the HandFrame leaving LeapWebSocketSource. Measured here, never asserted in tests.

palmpick and each peer are timed the same way (one warm-up, then best-of-N with the same N), and each
peer's row says how it was configured."""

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


def _best_of(fn, repeat: int, warm=None) -> tuple[float, list[float]]:
    """One untimed warm-up call (of `warm` if given, else of fn), then the best of `repeat` timed calls
    (seconds) and all of them."""
    (warm or fn)()
    runs = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        runs.append(time.perf_counter() - t)
    return min(runs), runs


def _lz(data: Path, repeat: int) -> dict[str, Any]:
    """palmpick's LZ-string decoder and the lzstring package on the same files, each warmed up once and
    timed best-of-`repeat`."""
    import lzstring

    files = sorted(data.rglob("*.lz"))
    mb = sum(p.stat().st_size for p in files) / 1e6
    texts = [p.read_text() for p in files]
    peer_decoder = lzstring.LZString()  # made once, as a loop over files would
    smallest = min(texts, key=len)  # both warmed up on the same file (a whole pass of lzstring takes minutes)
    ours: list[str] = []
    peer: list[str] = []
    t_ours, runs_ours = _best_of(
        lambda: ours.__setitem__(slice(None), [decompress_from_base64(x) for x in texts]),
        repeat,
        lambda: decompress_from_base64(smallest),
    )
    t_peer, runs_peer = _best_of(
        lambda: peer.__setitem__(slice(None), [peer_decoder.decompressFromBase64(x) for x in texts]),
        repeat,
        lambda: peer_decoder.decompressFromBase64(smallest),
    )
    return {
        "files": len(files),
        "mb": round(mb, 2),
        "repeat": repeat,
        "palmpick_s_per_mb": round(t_ours / mb, 4),
        "palmpick_spread_s_per_mb": [round(r / mb, 4) for r in sorted(runs_ours)],
        "lzstring_s_per_mb": round(t_peer / mb, 4),
        "lzstring_spread_s_per_mb": [round(r / mb, 4) for r in sorted(runs_peer)],
        "lzstring_config": f"lzstring {getattr(lzstring, '__version__', '1.0.4')} (pure Python), one "
        "LZString() for all files, decompressFromBase64 per file; the same warm-up (the smallest file) and "
        "best-of-N as palmpick",
        "speedup": round(t_peer / t_ours, 1),
        "identical": ours == peer,
    }


def _parse(data: Path, repeat: int = 3) -> dict[str, Any]:
    """Frame parsing: bare json.loads (the stdlib's C decoder) against json.loads + FrameIntake's parse and
    checks, the same frames, each warmed up once and timed best-of-`repeat`."""
    out = {}
    for label, rel in (
        ("v6_two_hands", "leapjs-playback/decoded/three-claps.json"),
        ("v1_inferred_fingers", "jaanga-gestification/leapmotion-01.json"),
    ):
        msgs = [m for m in iter_messages(data / rel) if isinstance(m, dict)]
        texts = [json.dumps(m) for m in msgs]

        def loads_only(texts: list[str] = texts) -> None:
            for s in texts:
                json.loads(s)

        def loads_parse_check(texts: list[str] = texts) -> None:
            intake = FrameIntake()
            for s in texts:
                intake.accept(json.loads(s))

        t_json, _ = _best_of(loads_only, repeat)
        t_all, _ = _best_of(loads_parse_check, repeat)
        out[label] = {
            "frames": len(texts),
            "json_loads_us": round(t_json / len(texts) * 1e6, 1),
            "loads_parse_check_us": round(t_all / len(texts) * 1e6, 1),
            "json_config": "stdlib json.loads (its C decoder) on each frame's text",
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
        "parse": _parse(data, repeat=2 if quick else 5),
        "synthetic": _synthetic(2.0 if quick else 20.0),
        "ws_loopback": _ws_latency(data, 200 if quick else 1100),
    }
