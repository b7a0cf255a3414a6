"""The latched stop in a real browser (Debian's chromium under Playwright) at 1280x720, on the real loop and
the MuJoCo arm: after E-STOP, "Picking ready" is refused and the page says why; "Reset stop" needs a second,
confirming click within RESET_CONFIRM_S (on a clock the test controls, so the expiry is tested too); the
reset moves nothing; then "Picking ready" works. Screenshots go to test-artifacts/."""

from __future__ import annotations

import numpy as np
import pytest

from palmpick.hmi.server import CONFIRM_LABEL, RESET_CONFIRM_S, RESET_LABEL
from tests._browser import ARTIFACTS, in_browser, press
from tests._browser import text as _text
from tests._browser import until as _until

pytestmark = pytest.mark.browser


class FakeClock:
    """The interface's clock for the reset's confirmation window, stepped by the test."""

    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


def test_estop_latches_until_a_confirmed_reset_that_moves_nothing(live_sim_dragged) -> None:
    in_browser(_scenario, live_sim_dragged)


def _frames_pass(live, n: int) -> bool:
    """Waits (by the loop's own frame count, not by time) until n more frames went through the loop."""
    start = live.loop.stats.frames
    return bool(_until(lambda: live.loop.stats.frames >= start + n, 30))


def _scenario(browser, live) -> None:
    ARTIFACTS.mkdir(exist_ok=True)
    loop, sim = live.loop, live.robot
    clock = FakeClock()
    live.interface.clock = clock
    page = browser.new_page(viewport={"width": 1280, "height": 720})
    page.goto(live.interface.url)
    page.get_by_role("button", name="EMERGENCY STOP").wait_for(timeout=30_000)
    assert _until(lambda: "Mode: zero" in _text(page))
    zero = np.array(sim.joints_deg())

    press(page.get_by_role("button", name="Picking ready"))
    assert _until(lambda: np.max(np.abs(np.array(sim.joints_deg()) - zero)) > 2.0, 30), "the arm never moved"
    press(page.get_by_role("button", name="EMERGENCY STOP"))
    assert _until(lambda: "STOPPED (latched): e-stop button" in _text(page)), _text(page)
    assert loop.modes.mode == "stopped" and loop.stop_cause == "e-stop button"
    page.screenshot(path=str(ARTIFACTS / "latch-stopped.png"))

    # a mode request does not release the latched stop: refused, and the page says why
    commands = loop.stats.commands
    press(page.get_by_role("button", name="Picking ready"))
    assert _until(lambda: "refused: mode Picking ready" in _text(page)), _text(page)
    assert "the stop is latched (e-stop button)" in _text(page)
    assert loop.modes.mode == "stopped" and not loop.modes.collaborative
    assert _frames_pass(live, 20)
    assert loop.stats.commands == commands  # nothing was sent

    # the first click only arms the reset; unconfirmed, it expires
    press(page.get_by_role("button", name=RESET_LABEL))
    assert _until(lambda: page.get_by_role("button", name=CONFIRM_LABEL).count() == 1)
    clock.t += RESET_CONFIRM_S + 0.5
    assert _until(lambda: "reset not confirmed in time" in _text(page)), _text(page)
    assert _until(lambda: page.get_by_role("button", name=RESET_LABEL).count() == 1)
    assert loop.modes.mode == "stopped"

    # Reset, confirmed: idle and held, nothing moves, nothing is sent
    before = np.array(sim.joints_deg())
    press(page.get_by_role("button", name=RESET_LABEL))
    confirm = page.get_by_role("button", name=CONFIRM_LABEL)
    assert _until(lambda: confirm.count() == 1)
    page.screenshot(path=str(ARTIFACTS / "latch-confirm.png"))
    clock.t += 1.0  # inside the confirmation window
    press(confirm)
    assert _until(lambda: loop.modes.mode == "idle"), loop.modes.mode
    assert _until(lambda: "Stop reset by interface: idle" in _text(page)), _text(page)
    assert not loop.modes.collaborative
    assert _frames_pass(live, 30)
    after = np.array(sim.joints_deg())
    moved = float(np.max(np.abs(after - before)))
    print(f"largest joint motion across the reset and 30 frames of idle: {moved:.4f} deg")
    assert moved < 0.05, f"the reset moved the arm by {moved} deg"
    assert np.max(np.abs(np.asarray(loop.measured) - before)) < 0.05  # the loop's own reading agrees
    assert loop.stats.commands == commands
    assert not page.get_by_role("button", name=RESET_LABEL).is_enabled()  # nothing left to reset

    # then the operator picks a mode, and it works
    press(page.get_by_role("button", name="Picking ready"))
    assert _until(lambda: "Mode: ready · collaborative on" in _text(page)), _text(page)
    assert _until(lambda: loop.stats.commands > commands + 10)
    # the arm goes on to the ready pose from wherever the stop held it (how far it had got before the stop
    # depends on the host's speed; it arrives either way)
    ready = np.asarray(loop.ready_deg)
    assert _until(lambda: np.max(np.abs(np.array(sim.joints_deg()) - ready)) < 1.0, 30), sim.joints_deg()
    page.close()
