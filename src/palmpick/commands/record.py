"""`palmpick record --hand leap --out FILE.jsonl`: what a live Leap service sends, as JSONL of messages."""

from __future__ import annotations

import argparse
import os
import threading
from pathlib import Path

from palmpick.commands._common import add_config_option, count, emit, output_file, positive_float


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--hand",
        choices=["leap", "leapc"],
        default="leap",
        help="the live source: leap = the Leap WebSocket (service v2-v4, Ultraleap bridge), "
        "leapc = Ultraleap's LeapC bindings (frames written as Leap v6 JSON)",
    )
    p.add_argument("--out", required=True, metavar="FILE.jsonl", type=output_file())
    p.add_argument(
        "--url",
        default=None,
        help="the Leap service (default: the config's hand.leap_url, ws://127.0.0.1:6437)",
    )
    p.add_argument("--duration", type=positive_float, default=None, metavar="S", help="stop after S seconds")
    p.add_argument("--frames", type=count, default=None, metavar="N", help="stop after N good frames")
    p.add_argument("--gestures", action="store_true", help="ask an old service for its gestures too")
    p.add_argument(
        "--connect-timeout",
        type=positive_float,
        default=3.0,
        metavar="S",
        help="give up if no service answers in S s",
    )
    add_config_option(p)


def run(args: argparse.Namespace) -> int:
    from palmpick.config import load_config
    from palmpick.hand.recording import JsonlRecorder

    out = Path(args.out)
    # Written under a hidden name until the first frame arrives, then renamed to --out (the file keeps
    # growing under its real name): a source that never answers leaves no empty file behind.
    partial = out.with_name(f".{out.name}.partial")
    leap_url = None if args.hand == "leapc" else args.url or load_config(args.config).hand.leap_url
    events: list[dict] = []
    named = False
    rec = JsonlRecorder(partial)
    try:
        src = _source(args, leap_url, rec, events)
        # The timer ends the recording even when the service sends nothing.
        timer = threading.Timer(args.duration, src.close) if args.duration is not None else None
        if timer is not None:
            timer.daemon = True
            timer.start()
        n = 0
        try:
            for _frame in src:
                n += 1
                if not named:
                    os.replace(partial, out)
                    named = True
                if args.frames is not None and n >= args.frames:
                    break
        except KeyboardInterrupt:
            pass
        finally:
            src.close()
            if timer is not None:
                timer.cancel()
    finally:
        rec.close()
        if not named and partial.exists():
            if rec.messages:  # the service answered but sent no frame before the end: keep what it sent
                os.replace(partial, out)
                named = True
            else:
                partial.unlink()
    emit(
        {
            "out": args.out if named else None,
            "messages": rec.messages,
            "frames": src.stats.frames,
            "dropped": src.stats.dropped,
            "hand": args.hand,
            "version": getattr(src, "version", 6),  # LeapC frames are written as v6 JSON
            "serviceVersion": getattr(src, "service_version", "leapc"),
            "events": [e.get("type") for e in events],
        }
    )
    return 0


def _source(args: argparse.Namespace, leap_url: str | None, rec, events: list):
    if args.hand == "leapc":
        from palmpick.hand.sources.leapc import LeapCSource

        return LeapCSource(on_message=rec.write, on_event=events.append)
    from palmpick.hand.sources.leap_ws import LeapWebSocketSource

    assert leap_url is not None  # run() names the service for every source but LeapC
    return LeapWebSocketSource(
        leap_url,
        gestures=args.gestures,
        connect_timeout_s=args.connect_timeout,
        on_message=rec.write,
        on_event=events.append,
    )
