"""`palmpick serve`: the operator interface in the browser, on a live robot and hand, every session recorded.

Loopback (127.0.0.1) unless --host says otherwise; any other host needs --token (the page is then opened
with ?token=...). The first line printed is `{"url", "robot", "hand", "record"}`; it then serves until
Ctrl-C (or SIGTERM), parks the arm and closes the recording.
"""

from __future__ import annotations

import argparse
import signal
import threading
import time
from datetime import UTC, datetime

from palmpick.commands._common import (
    add_config_option,
    add_session_options,
    emit,
    input_file,
    output_file,
    positive_float,
    removed_on_error,
    tcp_port,
)
from palmpick.errors import PalmpickError, UsageError


def add_arguments(p: argparse.ArgumentParser) -> None:
    # --robot none: the page's Communication panel connects one (and can switch it while serving)
    add_session_options(
        p, ("sim", "serial", "dynamixel", "none"), ("dragged", "leap", "replay"), "dragged", 6, 1
    )
    p.add_argument(
        "--host", default="127.0.0.1", help="listen address (default 127.0.0.1; others need --token)"
    )
    p.add_argument("--port", type=tcp_port, default=8080, help="port (default 8080; 0 picks a free one)")
    p.add_argument("--token", help="access token (>= 16 characters), required with a non-loopback --host")
    p.add_argument(
        "--record",
        metavar="FILE.mcap",
        type=output_file(".mcap"),
        help="session file (default palmpick-session-<UTC>.mcap)",
    )
    p.add_argument("--no-record", action="store_true", help="do not record the session")
    p.add_argument(
        "--seconds", type=positive_float, help="stop after this many seconds (default: until Ctrl-C)"
    )
    p.add_argument(
        "--camera",
        default="auto",
        help="the robot's camera: auto (default: the simulator's on the simulated arm, the first "
        "/dev/video* capture device on a real one), none, /dev/videoN, N, a video file or a stream URL",
    )
    p.add_argument("--open", action="store_true", help="open the page in the default browser")
    add_config_option(p)


def run(args: argparse.Namespace) -> int:
    from palmpick.config import load_config
    from palmpick.hmi.live import start_live
    from palmpick.hmi.server import ServeOptions, check_port

    options = ServeOptions(host=args.host, port=args.port, token=args.token)
    options.policy()  # refuse a public host without a token before touching any device
    check_port(options.host, options.port)  # and a taken port (unless --port 0): no quiet switch to another
    if args.hand.startswith("replay:"):
        input_file(args.hand.split(":", 1)[1], "recording")
    cfg = load_config(args.config)
    record = None
    if not args.no_record:
        record = args.record or f"palmpick-session-{datetime.now(UTC):%Y%m%d-%H%M%S}.mcap"
        if not args.record:  # the default lands in the current folder: checked as --record would be
            try:
                output_file(".mcap")(record)
            except argparse.ArgumentTypeError as exc:
                raise UsageError(f"{exc} (give --record FILE.mcap or --no-record)") from None
    with removed_on_error(record):  # a robot, hand or camera that fails to open leaves no empty session
        live = start_live(
            cfg, args.robot, args.hand, options, record, args.fruits, args.seed, camera_spec=args.camera
        )
    if live.interface is None:  # start_live serves the page before it returns
        raise PalmpickError("palmpick serve: the interface did not start")
    emit({"url": live.interface.url, "robot": args.robot, "hand": args.hand, "record": record})
    if args.open:
        import webbrowser

        webbrowser.open(live.interface.url)
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    end = time.monotonic() + args.seconds if args.seconds else None
    try:
        while not done.is_set() and live.alive():
            done.wait(0.2)
            if end is not None and time.monotonic() >= end:
                break
    except KeyboardInterrupt:
        pass
    finally:
        live.close()
    if live.error is not None:
        raise live.error
    return 0
