"""Helpers the subcommands share: one-object-per-line JSON output and the --config option."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any


def _clean(value: Any) -> Any:
    # JSON has no NaN/Infinity: those become null rather than invalid JSON.
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if hasattr(value, "tolist"):
        return _clean(value.tolist())
    return value


def emit(obj: dict[str, Any]) -> None:
    """Print one JSON object on one line and flush (consumers read line by line)."""
    sys.stdout.write(json.dumps(_clean(obj), separators=(", ", ": ")) + "\n")
    sys.stdout.flush()


def add_config_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", metavar="ROBOT.toml", help="robot config (default: the paper's arm)")
