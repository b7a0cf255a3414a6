"""`palmpick record --hand leap --out FILE.jsonl`: what a live Leap service sends, as JSONL of messages."""

from __future__ import annotations

import argparse
import threading

from palmpick.commands._common import add_config_option, emit
from palmpick.config import load_config
from palmpick.hand.recording import JsonlRecorder
from palmpick.hand.sources.leap_ws import LeapWebSocketSource
from palmpick.hand.sources.leapc import LeapCSource


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("record", help="record a live hand source as JSONL of WebSocket messages")
    p.add_argument(
        "--hand",
        choices=["leap", "leapc"],
        default="leap",
        help="the live source: leap = the Leap WebSocket (service v2-v4, Ultraleap bridge), "
        "leapc = Ultraleap's LeapC bindings (frames written as Leap v6 JSON)",
    )
    p.add_argument("--out", required=True, metavar="FILE.jsonl")
    p.add_argument(
        "--url",
        default=None,
        help="the Leap service (default: the config's hand.leap_url, ws://127.0.0.1:6437)",
    )
    p.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S seconds")
    p.add_argument("--frames", type=int, default=None, metavar="N", help="stop after N good frames")
    p.add_argument("--gestures", action="store_true", help="ask an old service for its gestures too")
    p.add_argument(
        "--connect-timeout", type=float, default=3.0, metavar="S", help="give up if no service answers in S s"
    )
    add_config_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    events: list[dict] = []
    with JsonlRecorder(args.out) as rec:
        src: LeapWebSocketSource | LeapCSource
        if args.hand == "leapc":
            src = LeapCSource(on_message=rec.write, on_event=events.append)
        else:
            src = LeapWebSocketSource(
                args.url or load_config(args.config).hand.leap_url,
                gestures=args.gestures,
                connect_timeout_s=args.connect_timeout,
                on_message=rec.write,
                on_event=events.append,
            )
        # The timer ends the recording even when the service sends nothing.
        timer = threading.Timer(args.duration, src.close) if args.duration is not None else None
        if timer is not None:
            timer.daemon = True
            timer.start()
        n = 0
        try:
            for _frame in src:
                n += 1
                if args.frames is not None and n >= args.frames:
                    break
        except KeyboardInterrupt:
            pass
        finally:
            src.close()
            if timer is not None:
                timer.cancel()
    emit(
        {
            "out": args.out,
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
