"""`palmpick demo` with its interface: the page is served while the mission runs at the wall clock's pace,
and after it (`--seconds` long here; until Ctrl-C by default)."""

from __future__ import annotations

import json
import subprocess
import sys
import urllib.request
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_demo_serves_the_interface_and_reports():
    exe = Path(sys.executable).with_name("palmpick")
    proc = subprocess.Popen(
        [str(exe), "demo", "--fruits", "0", "--seed", "3", "--port", "0", "--json", "--seconds", "3"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=REPO,
    )
    try:
        lines = []
        page = after = None
        url = ""
        for raw in proc.stdout:
            line = json.loads(raw)
            lines.append(line)
            if line.get("type") == "interface":
                url = line["url"]
                with urllib.request.urlopen(url, timeout=10) as resp:
                    page = resp.read().decode()
            elif "per_fruit" in line:  # the report: the mission is over, the page is still served
                with urllib.request.urlopen(url, timeout=10) as resp:
                    after = resp.status
        proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, proc.stderr.read()
    assert lines[0]["type"] == "start" and lines[0]["hand"] == "synthetic"
    assert page is not None and "<html" in page.lower()
    assert after == 200, "the page was gone when the mission ended"
    report = lines[-1]
    # no fruit: the operator switches collaboration on, the arm ramps to the ready pose and parks at exit
    assert report["fruits"] == 0 and report["limit_violations"] == 0 and report["parked"] is True
    # at the wall clock's pace (only the tree's 0.5 s settling runs ahead of it)
    assert report["wall_seconds"] > report["sim_seconds"] - 1.0
