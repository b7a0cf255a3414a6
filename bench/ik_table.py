"""The IK table of docs/results.md, rendered from one `palmpick bench ik --json` run.

usage: .venv/bin/python bench/ik_table.py [bench/results/ik.json]
"""

import json
import sys
from pathlib import Path

from palmpick.benchmarks.ik import render_markdown

if __name__ == "__main__":
    path = Path(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).parent / "results" / "ik.json")
    print(render_markdown(json.loads(path.read_text())))
