"""The interface in a real browser (Debian's chromium driven by Playwright) on the real control loop and
the MuJoCo arm: open the page, switch modes, see the arm move in the readouts, pick with the dragged
hand's double-tap button, press stop; a foreign page in the same browser cannot open the WebSocket.
Screenshots go to test-artifacts/."""

from __future__ import annotations

import http.server
import re
import threading
import time

import pytest

from tests._browser import ARTIFACTS, in_browser, open_tab, press
from tests._browser import text as _text
from tests._browser import until as _until

pytestmark = pytest.mark.browser

MEASURED = re.compile(r"Measured: θ1\s*(-?[\d.]+)°, θ2\s*(-?[\d.]+)°, θ3\s*(-?[\d.]+)°, θ4\s*(-?[\d.]+)°")


@pytest.fixture(scope="module")
def live(live_sim_dragged):
    """This module's tests share one session (conftest.py), in the order they are written."""
    return live_sim_dragged


def _measured(page) -> tuple[float, ...] | None:
    m = MEASURED.search(_text(page))
    return tuple(float(x) for x in m.groups()) if m else None


def test_modes_readouts_tap_and_stop(live) -> None:
    in_browser(_modes_readouts_tap_and_stop, live)


def _modes_readouts_tap_and_stop(browser, live) -> None:
    ARTIFACTS.mkdir(exist_ok=True)
    page = browser.new_page(viewport={"width": 1200, "height": 860})
    page.goto(live.interface.url)
    page.get_by_role("button", name="EMERGENCY STOP").wait_for(timeout=30_000)
    assert _until(lambda: "Mode: zero" in _text(page))
    zero = _until(lambda: _measured(page))
    assert zero == pytest.approx((90.0, 90.0, 0.0, 0.0), abs=0.5)  # zero mode: the arm straight up (2.8.2)

    # a mode the mode machine forbids from zero is refused on the page and changes nothing
    press(page.get_by_role("button", name="Fruit dropping"))
    assert _until(lambda: "refused: mode Fruit dropping" in _text(page))
    assert live.loop.modes.mode == "zero"

    press(page.get_by_role("button", name="Picking ready"))
    assert _until(lambda: "Mode: ready · collaborative on" in _text(page))
    ready = live.loop.ready_deg
    # the arm moves at the limited speed toward the ready pose, and the readouts follow it
    moving = _until(
        lambda: (q := _measured(page)) and max(abs(a - b) for a, b in zip(q, zero, strict=True)) > 2.0 and q
    )
    assert moving, "the measured joints never left the zero pose"
    arrived = _until(
        lambda: (q := _measured(page)) and max(abs(a - b) for a, b in zip(q, ready, strict=True)) < 1.5 and q,
        30,
    )
    assert arrived, f"the readouts never showed the ready pose {ready}"
    assert _until(lambda: live.loop.tracking, 10)
    page.screenshot(path=str(ARTIFACTS / "hmi-ready.png"))

    # the self-check window: every unit answers
    open_tab(page, "Self-check")
    press(page.get_by_role("button", name="Run self-check"))
    for unit in ("communication", "Leap data", "operating range", "manipulator motion"):
        assert _until(lambda u=unit: f"PASS {u}:" in _text(page), 10), _text(page)
    # the settings window: the steering hand goes to the loop
    open_tab(page, "Settings")
    page.get_by_label("Steering hand").first.click()
    page.get_by_role("option", name="left").click()
    assert _until(lambda: live.loop.hand_side == "left")
    # the confirmation is drawn on the page's next refresh after the loop took the setting
    assert _until(lambda: "done: steering hand = left" in _text(page)), _text(page)
    page.get_by_label("Steering hand").first.click()
    page.get_by_role("option", name="right").click()
    assert _until(lambda: live.loop.hand_side == "right")

    # the hand monitor shows the dragged hand
    open_tab(page, "Hand")
    assert _until(lambda: "Palm centre (mm): (0.0, 200.0, 0.0)" in _text(page))
    assert "Hand: right, confidence 1.00" in _text(page) and "Fingers: 5 extended of 5" in _text(page)
    assert "Palm velocity: 0 mm/s (0, 0, 0)" in _text(page)  # the dragged hand stands still
    open_tab(page, "Operate")

    # the dragged hand's double tap is recognised by the loop's own detector and starts the pick: one press.
    # The dragged hand samples each frame at its own scheduled instant and hands a stalled consumer the
    # frames it missed (hmi/drag_hand.py), so a busy host delays the tap but cannot cut it out; the pick is
    # awaited as an event. test_hmi_readouts.py checks the detection itself frame by frame.
    press(page.get_by_role("button", name="Double tap (pick)"))
    assert _until(lambda: "Mode: drop" in _text(page), 30), (
        f"the double tap did not start a pick: {_text(page)}"
    )
    assert len(live.loop.picks) == 1 and live.loop.picks[0].accepted
    page.screenshot(path=str(ARTIFACTS / "hmi-picking.png"))

    press(page.get_by_role("button", name="EMERGENCY STOP"))
    assert _until(lambda: "Mode: stopped" in _text(page))
    assert live.robot.stopped and not live.robot.knife_on
    # the arm holds where it was: in the simulator, and in the readouts once they caught up (the page
    # refreshes at 10 Hz from states published at 20 Hz, so the first reading may predate the stop)
    r1 = live.robot.joints_deg()
    time.sleep(0.6)
    q1 = _measured(page)
    time.sleep(1.0)
    q2, r2 = _measured(page), live.robot.joints_deg()
    assert r1 == pytest.approx(r2, abs=0.2), "the simulated arm moved after the emergency stop"
    assert q1 == pytest.approx(q2, abs=0.2) and q2 == pytest.approx(r2, abs=0.2), "the readouts kept moving"
    page.screenshot(path=str(ARTIFACTS / "hmi-stopped.png"))
    page.close()


class _Foreign(http.server.BaseHTTPRequestHandler):
    target = ""

    def do_GET(self):  # noqa: N802 - http.server's name
        page_url = self.target.replace("ws://", "http://") + "/"
        body = f"""<html><body><iframe id="robot" src="{page_url}" width="600" height="400"></iframe><script>
        window.result = "pending";
        const ws = new WebSocket("{self.target}", ["viser-v{__import__("viser").__version__}"]);
        ws.onopen = () => {{ window.result = "open"; }};
        ws.onerror = () => {{ if (window.result === "pending") window.result = "refused"; }};
        ws.onclose = () => {{ if (window.result === "pending") window.result = "refused"; }};
        </script></body></html>""".encode()
        self.send_response(200)
        self.send_header("Content-Type", "text/html")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, *a):
        pass


def test_a_foreign_page_in_the_same_browser_cannot_open_the_socket(live) -> None:
    in_browser(_foreign_page, live)


def _foreign_page(browser, live) -> None:
    before = (live.loop.modes.mode, len(live.loop.picks))
    _Foreign.target = f"ws://127.0.0.1:{live.interface.port}"
    evil = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _Foreign)
    threading.Thread(target=evil.serve_forever, daemon=True).start()
    try:
        page = browser.new_page()
        page.goto(f"http://127.0.0.1:{evil.server_address[1]}/")
        page.wait_for_function("window.result !== 'pending'", timeout=15_000)
        assert page.evaluate("window.result") == "refused"
        # nor can it frame the interface to catch the user's clicks: the browser refuses to show it
        time.sleep(1.0)
        framed = [f for f in page.frames if f != page.main_frame]
        assert framed and all(
            "EMERGENCY STOP" not in (f.content() if not f.is_detached() else "") for f in framed
        )
        # the same socket from the interface's own page opens: the refusal is the origin, not the socket
        own = browser.new_page()
        own.goto(live.interface.url)
        own.get_by_role("button", name="EMERGENCY STOP").wait_for(timeout=30_000)
        assert f"Mode: {before[0]}" in _until(lambda: _text(own) if "Mode:" in _text(own) else "")
        own.close()
        page.close()
    finally:
        evil.shutdown()
    assert (live.loop.modes.mode, len(live.loop.picks)) == before  # the foreign page changed nothing


TOKEN = "browser-token-0123456789abcdef"


@pytest.fixture()
def token_interface():
    """The interface with a token, on the real loop and the simulated arm (no hand: nothing moves)."""
    from palmpick.config import load_config
    from palmpick.control.loop import ControlLoop
    from palmpick.hmi.live import LockedControl
    from palmpick.hmi.server import Extras, OperatorInterface, ServeOptions
    from palmpick.robots.sim.robot import SimRobot
    from palmpick.robots.sim.scene import make_scene

    cfg = load_config()
    sim = SimRobot(cfg, make_scene(cfg, 2, 3))
    loop = ControlLoop(cfg, sim, sim.clock)
    loop.start()
    ui = OperatorInterface(
        LockedControl(loop, threading.RLock()), loop.bus, cfg, ServeOptions(port=0, token=TOKEN), Extras()
    )
    yield ui, loop
    ui.close()


def test_token_page_opens_only_with_the_token(token_interface) -> None:
    ui, loop = token_interface
    assert ui.url.endswith(f"/?token={TOKEN}")
    in_browser(_token_page, ui, loop)


def _token_page(browser, ui, loop) -> None:
    page = browser.new_page()
    resp = page.goto(f"http://127.0.0.1:{ui.port}/")
    assert resp.status == 401 and "no token" in page.inner_text("body")
    # with the token: the page loads, the cookie it sets rides on the WebSocket (opened from viser's
    # worker), the page connects and shows the loop's state, and its buttons reach the loop
    page.goto(ui.url)
    page.get_by_role("button", name="EMERGENCY STOP").wait_for(timeout=30_000)
    assert _until(lambda: "Mode: zero" in _text(page))
    press(page.get_by_role("button", name="EMERGENCY STOP"))
    assert _until(lambda: loop.modes.mode == "stopped")
    page.close()
    # a new browser context has no cookie: no page, no socket
    ctx = browser.new_context()
    other = ctx.new_page()
    assert other.goto(f"http://127.0.0.1:{ui.port}/").status == 401
    ctx.close()
