"""The picking assist on the operator's page, in Debian's chromium at 1280x720, on `palmpick serve`'s live
session with the simulator: the assist's level set with the page's slider (and its mode with the dropdown)
reaches the loop; a fruit the assist takes as meant is highlighted in the 3D view, circled in the robot
camera's picture as the page shows it, and named in the status bar; a cancel clears both and says why.

The assist's states are published on the live session's own bus as the assist publishes them (AssistState
on "assist", control/payloads.py), an intent on a fruit of the simulated scene at its position there: the
page is what is tested here, not the assist's choice of fruit (the session's real assist is given no
camera; test_browser_assist_live.py has it choose). Every wait is for a state in the page or the
loop, never a sleep; the timeouts only guard against a hang on a loaded host.

PALMPICK_SCREENSHOTS=docs/img (make screenshots) also saves docs/img/console-assist.png."""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import numpy as np
import pytest

from palmpick.config import load_config
from palmpick.control.payloads import AssistState, JointsCommand
from palmpick.hmi.camera_overlay import MEANT_RGB, RING_RADIUS_M, project
from palmpick.hmi.camera_stream import WORKER_PATH
from palmpick.hmi.live import start_live
from palmpick.hmi.server import ServeOptions
from palmpick.mission.inverse_mapping import palm_for_target
from tests._browser import in_browser, open_tab, until
from tests._browser import text as _text

pytestmark = pytest.mark.browser

REPO = Path(__file__).resolve().parents[1]
VIEWPORT = {"width": 1280, "height": 720}
TRACK_ID = 3  # the perception tracker's id of the meant fruit (any: the page shows it as given)
STANDOFF_M = 0.10  # the gripper this far short of the fruit, along the ray from the base: well in view
N_RING = 24  # points read round the ring in the page's picture

# The page's camera picture (the camera panel's canvas, drawn by the page's camera worker:
# hmi/camera_stream.py), read in that worker at the given pixels; null until its first frame is drawn.
READ_PIXELS = """([w, h, pts]) => {
  if (ctx === null || ctx.canvas.width !== w || ctx.canvas.height !== h) return null;
  const d = ctx.getImageData(0, 0, w, h).data;
  return pts.map(([u, v]) => { const o = (v * w + u) * 4; return [d[o], d[o + 1], d[o + 2]]; });
}"""


def _camera_worker(page):
    page.evaluate("0")  # Playwright's sync API takes in the page's events (a new worker) during a call
    return next((w for w in page.workers if w.url.endswith(WORKER_PATH)), None)


def _still(live) -> bool:
    """The measured arm stands where it was commanded (the dragged hand holds still)."""
    c = live.loop.latest.get("joints/command")
    if not isinstance(c, JointsCommand):
        return False
    return max(abs(a - b) for a, b in zip(c.joints_deg, live.robot.joints_deg(), strict=True)) < 0.3


def _aims_at(live, aim: np.ndarray) -> bool:
    target = live.loop.latest.get("target")
    return target is not None and np.allclose(target.target_m, aim, atol=0.03)


def _aim_at_a_fruit(live, cfg):
    """Steer the simulated arm with the dragged hand (eq. 28 read backwards) until a fruit stands well inside
    the gripper camera's picture: (fruit position m, its (u, v, depth) in the 320 x 240 picture)."""
    geometry = live.interface.extras.robot.camera_geometry
    live.interface.control.set_mode("ready")
    assert until(lambda: live.loop.tracking, 60)
    for p in live.robot.fruit_positions():
        r = math.hypot(p[0], p[1])
        aim = np.array([p[0] * (1 - STANDOFF_M / r), p[1] * (1 - STANDOFF_M / r), p[2]])
        live.interface.extras.dragged_hand.set_palm(tuple(palm_for_target(aim, cfg.mapping)))
        assert until(lambda aim=aim: _aims_at(live, aim), 20)
        assert until(lambda: _still(live), 30)
        at = project(*geometry(320, 240), p)
        if at is not None and 60 < at[0] < 260 and 60 < at[1] < 180:
            return np.asarray(p), at
    raise AssertionError("no fruit of the scene came into the gripper camera's view")


def _ring_points(u: float, v: float, radius_px: float) -> list[list[int]]:
    """N_RING angles round the ring, three pixels each across it (radius - 1, radius, radius + 1)."""
    a = np.linspace(0.0, 2 * np.pi, N_RING, endpoint=False)
    return [
        [round(u + (radius_px + dr) * math.cos(t)), round(v + (radius_px + dr) * math.sin(t))]
        for t in a
        for dr in (-1.0, 0.0, 1.0)
    ]


def _near(px, rgb, tol: float) -> float:
    """The share of the ring's angles where one of its three pixels is within tol (the largest channel
    difference) of rgb: the JPEG in between blurs a 3 px ring's edges into its neighbours."""
    d = np.abs(np.asarray(px, dtype=float) - np.asarray(rgb, dtype=float)).max(axis=1)
    return float((d.reshape(N_RING, 3).min(axis=1) <= tol).mean())


def test_the_page_sets_the_assist_highlights_the_meant_fruit_and_clears_a_cancel(tmp_path: Path) -> None:
    cfg = load_config()
    # the camera at 10 frames/s: enough to see the ring come and go, and less for software WebGL to draw
    live = start_live(cfg, "sim", "dragged", ServeOptions(port=0, camera_hz=10.0), None, fruits=2)
    # the states are the test's here: the live session's own assist is given no camera, so that it never
    # publishes one of its own between them (tests/test_browser_assist_live.py shows the real one)
    live.fruit.use(None, None, "the test publishes the assist's states")
    try:
        in_browser(_scenario, live, cfg)
    finally:
        live.close(park=False)
    assert live.error is None


def _scenario(browser, live, cfg) -> None:
    ui = live.interface
    t0 = time.monotonic()
    page = browser.new_page(viewport=VIEWPORT)
    page.set_default_timeout(90_000)  # a hang guard: a loaded host draws the first page slowly
    page.goto(ui.url, wait_until="commit")
    # the arm is steered to look at a fruit while the page loads
    fruit_m, (u, v, depth) = _aim_at_a_fruit(live, cfg)
    k, _ = ui.extras.robot.camera_geometry(320, 240)
    ring = _ring_points(u, v, k.fy * RING_RADIUS_M / depth)
    print(
        f"fruit at {np.round(fruit_m, 3)} m: ({u:.0f}, {v:.0f}) px, {depth:.3f} m deep; {time.monotonic() - t0:.1f} s"
    )
    page.get_by_role("button", name="EMERGENCY STOP").wait_for(timeout=90_000)
    print(f"the page is up {time.monotonic() - t0:.1f} s")
    assert until(lambda: "Assist: off" in _text(page), 60), _text(page)  # the config's start: off

    # the mode and the level from the page's own controls, and the loop takes them
    open_tab(page, "Settings")
    mode = page.locator("label", has_text="Assist mode").first
    select = page.locator(f'[id="{mode.get_attribute("for")}"]')
    select.wait_for(state="visible")
    select.click(force=True, no_wait_after=True)
    option = page.get_by_role("option", name="snap", exact=True)
    option.wait_for(state="visible")
    option.click(force=True, no_wait_after=True)
    assert until(lambda: live.loop.assist_mode == "snap", 20), (live.loop.assist_mode, ui.action_md.content)
    assert until(lambda: "Assist: snap, level 0.50: no fruit meant" in _text(page)), _text(page)
    level = page.locator("label", has_text="Assist level").first
    thumb = page.locator(f'[id="{level.get_attribute("for")}"] [role="slider"]')
    thumb.focus()
    for _ in range(4):  # the keyboard's steps, 0.05 each: 0.50 -> 0.30
        thumb.press("ArrowLeft")
    assert until(lambda: math.isclose(live.loop.assist_level, 0.3, abs_tol=1e-9), 20), live.loop.assist_level
    assert until(lambda: "Assist: snap, level 0.30: no fruit meant" in _text(page)), _text(page)
    print(f"the assist's settings set from the page {time.monotonic() - t0:.1f} s")
    assert "refused" not in ui.action_md.content, ui.action_md.content

    # the picture as the page shows it, before anything is meant: the server's frame, decoded in the page
    worker = until(lambda: _camera_worker(page), 60)
    assert worker is not None, "the page started no camera worker"

    def shown():
        return worker.evaluate(READ_PIXELS, [320, 240, ring])

    served = ui.camera.shown
    plain = np.asarray([served[y, x] for x, y in ring], dtype=float)  # (the ring's points lie inside)

    def like_served() -> bool:
        px = shown()
        return px is not None and np.abs(np.asarray(px, float) - plain).max(axis=1).mean() < 25

    assert until(like_served, 30), (shown(), plain)
    before = shown()
    assert _near(before, MEANT_RGB, 60) < 0.25, before  # the scene itself is not the ring's yellow

    # the assist takes the fruit as meant: published on the session's bus as the assist does
    bus = live.loop.bus
    bus.publish("assist", 0, AssistState("snap", 0.3, "intent", TRACK_ID, tuple(fruit_m), 0.82))
    assert until(lambda: "Assist: fruit 3 meant (82 %)" in _text(page), 20), _text(page)
    halo = ui.assist_highlight.halo
    assert until(lambda: halo.visible and ui.assist_highlight.label.visible, 10)
    assert np.allclose(halo.position, fruit_m) and tuple(halo.color) == MEANT_RGB
    assert ui.assist_highlight.label.text == "fruit 3 meant (82 %)"
    # the ring in the picture the page shows, where the fruit projects (JPEG blurs a 2 px ring: most of it)
    assert until(lambda: _near(shown(), MEANT_RGB, 70) >= 0.75, 20), shown()
    lit = shown()
    lit_share, before_share = _near(lit, MEANT_RGB, 70), _near(before, MEANT_RGB, 70)
    print(f"ring points yellow in the page: {lit_share:.0%} (before: {before_share:.0%})")
    assert lit_share - before_share >= 0.5
    print(f"highlighted {time.monotonic() - t0:.1f} s")
    if os.environ.get("PALMPICK_SCREENSHOTS"):
        _picture(page)

    # the hand moves away: the assist cancels, the highlight goes, the reason is shown
    bus.publish("assist", 0, AssistState("snap", 0.3, "cancelled", reason="hand moved away"))
    assert until(lambda: "Assist cancelled: hand moved away" in _text(page), 20), _text(page)
    assert until(lambda: not halo.visible and not ui.assist_highlight.label.visible, 10)
    assert until(lambda: _near(shown(), MEANT_RGB, 70) < 0.25, 20), shown()
    after = np.asarray(shown(), float)
    assert np.abs(after - np.asarray(before, float)).max(axis=1).mean() < 25  # the plain picture again
    assert live.loop.modes.mode == "ready" and live.loop.stats.limit_violations == 0
    print(f"cancelled {time.monotonic() - t0:.1f} s")
    page.close()


def _picture(page) -> None:
    from tests.test_console_demo import _close_notice, _screenshot

    _close_notice(page)
    asked = Path(os.environ["PALMPICK_SCREENSHOTS"])
    out = asked if asked.is_absolute() else REPO / asked
    out.mkdir(parents=True, exist_ok=True)
    _screenshot(page, out / "console-assist.png")
