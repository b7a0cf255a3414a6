"""palmpick bench KIND --json: benchmarks measured in one run beside the peers, reported as ratios."""

from __future__ import annotations

import argparse
import importlib

from palmpick.commands._common import SEED, add_config_option, emit, int_in

FRAMES = int_in(1, 100_000)

# kind -> "module:function(config, args) -> dict"
KINDS = {
    "ik": "palmpick.benchmarks.ik:from_cli",
    "signal": "palmpick.benchmarks.signal:from_cli",
    "latency": "palmpick.commands.bench_latency:from_cli",
    "remote": "palmpick.benchmarks.remote:from_cli",
    "loop": "palmpick.commands.bench_loop:from_cli",
    "perception": "palmpick.benchmarks.perception:from_cli",
    "interface": "palmpick.benchmarks.interface:from_cli",
    "harvest": "palmpick.benchmarks.harvest:from_cli",
}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("kind", choices=sorted(KINDS))
    p.add_argument("--json", action="store_true")
    p.add_argument("--quick", action="store_true", help="fewer targets/frames (a smoke run, not for figures)")
    p.add_argument(
        "--seed", type=SEED, default=None, help="perception, harvest: the first scene's seed (default 1)"
    )
    p.add_argument(
        "--frames", type=FRAMES, default=None, help="perception: camera poses measured (default 200)"
    )
    p.add_argument("--fruits", type=int_in(1, 30), default=None, help="harvest: fruit per tree (default 12)")
    p.add_argument(
        "--trees", type=int_in(1, 100), default=None, help="harvest: trees, seeds S..S+K-1 (default 1)"
    )
    p.add_argument(
        "--assist",
        type=_modes,
        default=None,
        help="harvest: the assist modes, a comma list of off, snap, auto (default all three)",
    )
    add_config_option(p)


def _modes(text: str) -> str:
    from palmpick.benchmarks.harvest import parse_modes

    try:
        return ",".join(parse_modes(text))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def run(args: argparse.Namespace) -> int:
    from palmpick.config import load_config

    module, func = KINDS[args.kind].split(":")
    result = getattr(importlib.import_module(module), func)(load_config(args.config), args)
    if args.json:
        emit(result)
    else:
        for key, value in result.items():
            print(f"{key}: {value}")
    return 0
