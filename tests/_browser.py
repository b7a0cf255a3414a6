"""What the browser tests share: Debian's chromium under Playwright in a thread of its own, a click that
does not wait for the 3D view to settle, and polling a condition instead of sleeping."""

from __future__ import annotations

import threading
from pathlib import Path

from tests._wait import until as _until
from tests.conftest import need_extra, unavailable

CHROMIUM = Path("/usr/bin/chromium")
ARTIFACTS = Path(__file__).resolve().parents[1] / "test-artifacts"
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
]


def in_browser(scenario, *args, timeout: float = 240.0) -> None:
    """Run scenario(browser, *args) with Playwright in a thread of its own.

    Playwright's sync API runs on greenlets, and on CPython 3.11 a greenlet switch leaves the thread's
    recursion counter off, after which any ast.parse/compile in that thread raises "AST constructor
    recursion depth mismatch" (seen here in pytest's summary, importing hypothesis). A separate thread
    keeps the test runner's own thread clean. Exceptions (assertions included) are re-raised here.
    """
    need_extra("playwright")
    if not CHROMIUM.exists():
        unavailable("Debian chromium is missing: run scripts/setup.sh (make setup), which installs it")
    failure: list[BaseException] = []

    def body() -> None:
        from playwright.sync_api import sync_playwright

        try:
            with sync_playwright() as p:
                b = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
                try:
                    scenario(b, *args)
                finally:
                    b.close()
        except BaseException as exc:  # noqa: BLE001 - handed to the test's thread
            failure.append(exc)

    t = threading.Thread(target=body, name="playwright")
    t.start()
    t.join(timeout=timeout)
    assert not t.is_alive(), "the browser scenario hung"
    if failure:
        raise failure[0]


def press(locator) -> None:
    """Click like a user, but without Playwright's wait for two equal animation frames: swiftshader on a
    loaded 2-core host renders the 3D view so slowly that "stable" can take longer than the test. The
    element must still be visible and enabled, and the click is a real DOM click the page handles."""
    locator.wait_for(state="visible", timeout=90_000)  # a hang guard: a loaded host draws the page slowly
    assert locator.is_enabled()
    locator.dispatch_event("click")


def text(page) -> str:
    return page.inner_text("body")


def until(pred, timeout: float = 20.0):
    """pred()'s first truthy value within timeout seconds (polled every 0.1 s), else its last value."""
    return _until(pred, timeout, 0.1)


def open_tab(page, name: str) -> None:
    """Select one of the console's tabs (viser's dock tabs answer the pointer, which a synthetic DOM click
    does not send): a real click, without Playwright's wait for a still 3D view; then wait until it is
    the selected one."""
    tab = page.get_by_role("tab", name=name, exact=True)
    tab.wait_for(state="visible", timeout=90_000)
    if tab.get_attribute("aria-selected") == "true":
        return
    tab.click(force=True, no_wait_after=True, timeout=60_000)
    assert until(lambda: tab.get_attribute("aria-selected") == "true"), f"the tab {name} did not open"
