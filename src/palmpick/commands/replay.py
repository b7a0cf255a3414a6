"""`palmpick replay FILE --json [--frames]`: a recording through the pipeline (DESIGN.md contract)."""

from __future__ import annotations

import argparse

from palmpick.commands._common import add_config_option, emit
from palmpick.config import load_config
from palmpick.hand.config import SIDES
from palmpick.hand.intake import FrameStats
from palmpick.hand.sources.replay import paced, read_recording
from palmpick.pipeline import Pipeline
from palmpick.pipeline import run as run_pipeline


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("replay", help="run a Leap recording through the pipeline (taps, picks, frames)")
    p.add_argument(
        "file", metavar="FILE", help="JSONL of WebSocket messages, leapjs-playback .json/.lz, JSON array"
    )
    p.add_argument("--json", action="store_true", help="one JSON object per line (the default output)")
    p.add_argument("--frames", action="store_true", help="also one line per frame")
    p.add_argument(
        "--hand-side",
        choices=SIDES,
        default=None,
        help="the steering hand when two are in view (default: the config's hand.steering_side, right)",
    )
    p.add_argument(
        "--speed",
        type=float,
        default=0.0,
        help="replay pace: 1 = as recorded, 0 = as fast as possible (default)",
    )
    add_config_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    stats = FrameStats()
    config = load_config(args.config)
    side = args.hand_side or config.hand.steering_side
    frames = paced(read_recording(args.file, stats), args.speed)
    for record in run_pipeline(frames, Pipeline(hand_side=side, config=config), stats):
        if record["type"] == "frame" and not args.frames:
            continue
        emit(record)
    return 0
