"""palmpick bench KIND --json: benchmarks measured in one run beside the peers, reported as ratios."""

from __future__ import annotations

import argparse
import importlib

from palmpick.commands._common import add_config_option, emit

# kind -> "module:function(config, args) -> dict"
KINDS = {
    "ik": "palmpick.benchmarks.ik:from_cli",
    "signal": "palmpick.benchmarks.signal:from_cli",
    "latency": "palmpick.commands.bench_latency:from_cli",
    "remote": "palmpick.benchmarks.remote:from_cli",
    "loop": "palmpick.commands.bench_loop:from_cli",
    "interface": "palmpick.benchmarks.interface:from_cli",
}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("kind", choices=sorted(KINDS))
    p.add_argument("--json", action="store_true")
    p.add_argument("--quick", action="store_true", help="fewer targets/frames (a smoke run, not for figures)")
    add_config_option(p)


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
