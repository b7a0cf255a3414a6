"""Hand input benchmarks (palmpick.benchmarks.hand): one JSON line.

usage: .venv/bin/python bench/bench_hand.py [--quick] [--data ../shared/data/leap]
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from palmpick.benchmarks.hand import run

DEFAULT = Path(
    os.environ.get("PALMPICK_LEAP_DATA", Path(__file__).resolve().parents[1] / "../shared/data/leap")
)

if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--data", type=Path, default=DEFAULT)
    a = ap.parse_args()
    print(json.dumps(run(a.data.resolve(), a.quick)))
