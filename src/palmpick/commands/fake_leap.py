"""`palmpick fake-leap FILE [--port 6437] [--loop] [--profile ...]`: a recording served as a Leap service."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from palmpick.commands._common import emit, input_file, input_path, positive_float, tcp_port
from palmpick.errors import InputError, PalmpickError, UsageError
from palmpick.hand.wire import DEFAULT_PORT, PROFILES


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "file",
        metavar="FILE",
        type=input_path,
        help="a recording (any format palmpick replay reads), or synthetic[:SEED] for the synthetic operator",
    )
    p.add_argument(
        "--port", type=tcp_port, default=DEFAULT_PORT, help=f"TCP port (default {DEFAULT_PORT}; 0 = any)"
    )
    p.add_argument("--host", default="127.0.0.1", help="listen address (default loopback)")
    p.add_argument("--loop", action="store_true", help="start the recording again at its end")
    p.add_argument(
        "--profile",
        choices=sorted(PROFILES),
        default="v2",
        help="which server to imitate: Leap service v1-v4 or the UltraleapTrackingWebSocket bridge",
    )
    p.add_argument(
        "--speed", type=positive_float, default=1.0, help="pace relative to the recording (default 1)"
    )
    p.add_argument(
        "--after-end",
        choices=("empty", "silent"),
        default="empty",
        help="after the recording (without --loop): frames with no hands, as a real service sends when "
        "the hand has left (default), or silence",
    )


def run(args: argparse.Namespace) -> int:
    import asyncio

    from palmpick.hand.fake_leap import FakeLeapService, load_frames

    text = args.file
    if not Path(text).exists() and (text == "synthetic" or text.startswith("synthetic:")):
        if not re.fullmatch(r"synthetic(:\d+)?", text):
            raise UsageError(
                f"{text!r}: the synthetic operator's seed is a whole number >= 0 (synthetic:SEED)"
            )
    else:
        input_file(text, "recording")
    frames = load_frames(text)
    if not frames:
        raise InputError(f"{text}: no frames to serve")
    service = FakeLeapService(
        frames,
        profile=args.profile,
        loop=args.loop,
        speed=args.speed,
        host=args.host,
        port=args.port,
        after_end=args.after_end,
    )

    async def main() -> None:
        try:
            await service.start()
        except OSError as exc:  # port in use, address not local...
            raise PalmpickError(f"cannot listen on {args.host}:{args.port}: {exc.strerror or exc}") from exc
        emit(
            {
                "url": service.url,
                "port": service.port,
                "profile": args.profile,
                "frames": len(frames),
                "loop": args.loop,
                "paths": [f"/v{v}.json" for v in service.profile.versions],
            }
        )
        try:
            await asyncio.Future()  # serve until interrupted
        finally:
            await service.close()

    try:
        asyncio.run(main())
    except KeyboardInterrupt:
        pass
    return 0
