"""`palmpick demo` as an operator watches it, in Debian's chromium at 1280x720: the console while the
synthetic operator picks, mid-pick, and after the mission (the report in the page, which keeps serving, its
stop still answering) until Ctrl-C ends the demo.

It runs when asked for the pictures, PALMPICK_SCREENSHOTS naming their folder (PALMPICK_SCREENSHOTS=docs/img
for the README's: console-demo.png, console-picking.png, console-stopped.png): a six-fruit mission at the
wall clock's pace takes two minutes, and a loaded two-core host may take a minute to draw the page first.
test_demo_interface.py checks every run that the page outlives the mission. Every wait is for a state in
the page or a line of the demo, never a sleep."""

from __future__ import annotations

import json
import os
import queue
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from tests._browser import in_browser, open_tab, press, until
from tests._browser import text as _text


def _until(pred, timeout: float = 60.0):
    """A state awaited in the page; the timeout only guards against a hang (this host may be loaded)."""
    return until(pred, timeout)


pytestmark = pytest.mark.browser

REPO = Path(__file__).resolve().parents[1]
VIEWPORT = {"width": 1280, "height": 720}
PICKING = re.compile(r"Pick phase: (closing|cutting|twisting|carrying|releasing|returning)")


ASKED = os.environ.get("PALMPICK_SCREENSHOTS")


def _shots_dir() -> Path:
    assert ASKED
    out = REPO / ASKED if not Path(ASKED).is_absolute() else Path(ASKED)
    out.mkdir(parents=True, exist_ok=True)
    return out


def _screenshot(page, path: Path) -> None:
    """A PNG of the window; with Pillow, reduced to a 256-colour palette (the README's pictures stay a
    few tens of kB each)."""
    page.screenshot(path=str(path))
    try:
        from PIL import Image
    except ImportError:
        return
    with Image.open(path) as img:
        small = img.convert("RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT)
    small.save(path, optimize=True)


def _close_notice(page) -> None:
    """Close viser's "Software WebGL rendering detected" notice (this host has no GPU) as an operator
    would, by its close button, so the pictures show the 3D view and not the notice."""
    notice = page.locator(".mantine-Notification-root").filter(has_text="Software WebGL")
    if not _until(lambda: notice.count() > 0, 30):
        return  # a GPU after all: no notice
    notice.locator("button").last.click(force=True, no_wait_after=True)
    assert _until(lambda: notice.count() == 0, 30), "the notice did not close"


def test_demo_console_serves_on_after_the_mission(tmp_path: Path) -> None:
    exe = Path(sys.executable).with_name("palmpick")
    proc = subprocess.Popen(
        [str(exe), "demo", "--fruits", "6", "--seed", "7", "--port", "0", "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=REPO,
    )
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=lambda: [lines.put(json.loads(raw)) for raw in proc.stdout], daemon=True).start()
    seen: list[dict] = []

    def next_line(pred, timeout: float = 300.0) -> dict:
        while True:
            line = lines.get(timeout=timeout)
            seen.append(line)
            if pred(line):
                return line

    try:
        url = next_line(lambda line: line.get("type") == "interface", 120)["url"]
        in_browser(_watch, url, next_line, _shots_dir(), timeout=600)
        assert proc.poll() is None, "the demo ended by itself after its mission"
        proc.send_signal(signal.SIGINT)  # Ctrl-C
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, proc.stderr.read()
    while not lines.empty():
        seen.append(lines.get())
    report = seen[-1]
    assert report["fruits"] == 6 and report["limit_violations"] == 0, report


def _watch(browser, url: str, next_line, shots: Path) -> None:
    page = browser.new_page(viewport=VIEWPORT)
    page.set_default_timeout(120_000)  # a hang guard: the first render on a loaded host is slow
    t0 = time.monotonic()
    page.goto(url)
    page.get_by_role("button", name="EMERGENCY STOP").wait_for(timeout=120_000)
    print(f"the page drew its stop {time.monotonic() - t0:.1f} s after it was opened")
    _close_notice(page)
    assert _until(lambda: "Mode: ready · collaborative on" in _text(page), 120), _text(page)
    assert _until(lambda: "Robot: connected: sim (MuJoCo)" in _text(page), 30), _text(page)
    assert "Mission over" not in _text(page), "the page was drawn only after the mission: no pictures of it"
    _screenshot(page, shots / "console-demo.png")
    # mid-pick: the status bar shows the pick's phase as the simulated arm reports it
    assert _until(lambda: PICKING.search(_text(page)), 240), _text(page)
    _screenshot(page, shots / "console-picking.png")
    report = next_line(lambda line: "per_fruit" in line)
    assert report["fruits"] == 6
    # the mission is over and the page is still there, with the report and its table
    assert _until(lambda: "Mission over: picked" in _text(page), 60), _text(page)
    open_tab(page, "Report")
    assert _until(lambda: "fruit0" in _text(page), 30), _text(page)
    # its stop still answers
    press(page.get_by_role("button", name="EMERGENCY STOP"))
    assert _until(lambda: "STOPPED (latched): e-stop button" in _text(page), 30), _text(page)
    open_tab(page, "Operate")
    _screenshot(page, shots / "console-stopped.png")
    page.close()
