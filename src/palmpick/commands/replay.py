"""`palmpick replay FILE --json [--frames]`: a recording through the pipeline (its output: docs/architecture.md, "What the commands print")."""

from __future__ import annotations

import argparse
import itertools

from palmpick.commands._common import (
    add_config_option,
    emit,
    input_file,
    input_path,
    nonnegative_float,
)
from palmpick.errors import InputError
from palmpick.hand.config import SIDES


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "file",
        metavar="FILE",
        type=input_path,
        help="JSONL of WebSocket messages, leapjs-playback .json/.lz, JSON array",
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
        type=nonnegative_float,
        default=0.0,
        help="replay pace: 1 = as recorded, 0 = as fast as possible (default)",
    )
    add_config_option(p)


def run(args: argparse.Namespace) -> int:
    from palmpick.config import load_config
    from palmpick.hand.intake import FrameStats
    from palmpick.hand.sources.replay import paced, read_recording
    from palmpick.pipeline import Pipeline
    from palmpick.pipeline import run as run_pipeline

    stats = FrameStats()
    config = load_config(args.config)
    side = args.hand_side or config.hand.steering_side
    good = read_recording(input_file(args.file, "recording"), stats)
    first = next(good, None)
    if first is None:
        # nothing to run: an empty summary with exit 0 would read as a recording that had no taps
        reasons = ", ".join(f"{k} {v}" for k, v in sorted(stats.reasons.items()))
        raise InputError(
            f"{args.file}: no frames"
            + (f" ({stats.dropped} dropped: {reasons}; last: {stats.last_error})" if stats.dropped else "")
        )
    frames = paced(itertools.chain([first], good), args.speed)
    for record in run_pipeline(frames, Pipeline(hand_side=side, config=config), stats):
        if record["type"] == "frame" and not args.frames:
            continue
        emit(record)
    return 0
