"""The assist's controls on the page (hmi/assist_panel.py) against the real loop's settings: the page's
changes reach the loop; the loop's state comes back, and one made elsewhere (another page) is shown; the
echo of the page's own earlier step never sets a control back while the operator moves it on; a refusal
is shown and the control returns to the loop's value."""

from __future__ import annotations

import math

import pytest

from palmpick.control.payloads import AssistState
from palmpick.hmi.assist_panel import AssistPanel
from palmpick.hmi.security import AccessPolicy
from palmpick.hmi.viser_gate import open_viser
from tests.test_control_loop import Rig


@pytest.fixture
def gui():
    server = open_viser(AccessPolicy(host="127.0.0.1"), 0, label="test")
    yield server.gui
    server.stop()


class Calls:
    """The page's `call`: what it said (done / refused) and whether it was done."""

    def __init__(self) -> None:
        self.said: list[str] = []

    def __call__(self, what, fn, *args) -> bool:
        try:
            fn(*args)
        except Exception as exc:  # noqa: BLE001 - shown as the page shows it
            self.said.append(f"refused: {what}: {exc}")
            return False
        self.said.append(f"done: {what}")
        return True


def _published(rig) -> list[dict]:
    return [p for topic, _, p in rig.events if topic == "assist"]


def test_the_page_sets_the_loop_and_follows_it_without_setting_a_moving_slider_back(config, gui) -> None:
    rig = Rig(config)
    calls = Calls()
    panel = AssistPanel(gui, AssistState("off", 0.5, "idle"), calls, rig.loop.set_setting)
    panel.follow(AssistState("off", 0.5, "idle"))  # the session's start, as the page seeds it
    assert (panel.mode.value, panel.level.value) == ("off", 0.5) and not _published(rig)

    panel.mode.value = "snap"  # the operator's choice, as the page's dropdown sends it
    assert rig.loop.assist_mode == "snap" and calls.said[-1] == "done: assist = snap"
    snap = rig.loop.latest["assist"]
    # the slider stepped twice before the page's refresh shows the loop's state of the first step
    panel.level.value = 0.45
    first = rig.loop.latest["assist"]
    panel.level.value = 0.40
    second = rig.loop.latest["assist"]
    assert rig.loop.assist_level == 0.40
    for state in (snap, first):  # late: the echoes of the page's own earlier requests
        panel.follow(state)
        assert panel.level.value == 0.40 and panel.mode.value == "snap", state
    panel.follow(second)
    assert panel.level.value == 0.40 and rig.loop.assist_level == 0.40
    assert panel.phase_md.content == "**Assist**: snap, level 0.40: no fruit meant"
    n = len(_published(rig))

    # another page (or a remote station) changes both: shown here, and nothing asked again
    rig.loop.set_setting("assist", "auto")
    rig.loop.set_setting("assist_level", 0.8)
    panel.follow(rig.loop.latest["assist"])
    assert (panel.mode.value, panel.level.value) == ("auto", 0.8)
    assert len(_published(rig)) == n + 2  # only the other page's two changes
    panel.follow(rig.loop.latest["assist"])  # the same event again (a refresh for another topic)
    assert (panel.mode.value, panel.level.value) == ("auto", 0.8)

    # the assist's own states carry the mode and level too: a meant fruit is named
    panel.follow(AssistState("auto", 0.8, "intent", 5, (0.0, 0.35, 0.05), 0.64))
    assert panel.phase_md.content == "**Assist**: fruit 5 meant (64 %)"
    assert (rig.loop.assist_mode, rig.loop.assist_level) == ("auto", 0.8)


def test_a_refused_change_is_shown_and_the_control_returns_to_the_loops_value(gui) -> None:
    asked = []

    def refuse(key, value):
        asked.append((key, value))
        raise ValueError("the remote station refuses settings while a pick runs")

    calls = Calls()
    panel = AssistPanel(gui, AssistState("snap", 0.5, "idle"), calls, refuse)
    panel.mode.value = "auto"
    assert panel.mode.value == "snap"
    assert calls.said[-1] == "refused: assist = auto: the remote station refuses settings while a pick runs"
    panel.level.value = 0.9
    assert math.isclose(panel.level.value, 0.5) and calls.said[-1].startswith("refused: assist level = 0.90")
    assert asked == [("assist", "auto"), ("assist_level", 0.9)]  # each asked once, no loop of retries


def test_a_robot_switch_forgets_the_meant_fruit_but_keeps_the_mode_and_level() -> None:
    from palmpick.hmi.state import InterfaceState

    st = InterfaceState()
    st("assist", 10, AssistState("auto", 0.7, "confirmed", 2, (0.0, 0.3, 0.1), 0.9))
    st.forget_arm()  # Communication's Connect swapped the robot: its scene's fruit are not the new one's
    assert st.view().event("assist", AssistState) == AssistState("auto", 0.7, "idle")


def test_the_3d_halo_follows_the_phase() -> None:
    from palmpick.hmi.camera_overlay import CONFIRMED_RGB, MEANT_RGB
    from palmpick.hmi.highlight3d import FruitHighlight

    server = open_viser(AccessPolicy(host="127.0.0.1"), 0, label="test")
    try:
        h = FruitHighlight(server.scene)
        assert not h.halo.visible and not h.label.visible
        at = (0.02, 0.36, 0.08)
        h.show(AssistState("snap", 0.5, "intent", 3, at, 0.82))
        assert h.halo.visible and h.label.visible and tuple(h.halo.color) == MEANT_RGB
        assert tuple(h.halo.position) == pytest.approx(at) and h.label.text == "fruit 3 meant (82 %)"
        assert h.label.position[2] > at[2]  # above the halo, clear of the fruit
        h.show(AssistState("auto", 0.5, "confirmed", 3, at, 1.0))
        assert tuple(h.halo.color) == CONFIRMED_RGB and tuple(h.outline.color) == CONFIRMED_RGB
        assert h.label.text == "fruit 3: confirmed"
        for gone in (AssistState("auto", 0.5, "cancelled", reason="hand moved away"), None):
            h.show(AssistState("auto", 0.5, "confirmed", 3, at, 1.0))
            h.show(gone)
            assert not h.halo.visible and not h.label.visible and not h.visible
    finally:
        server.stop()


def test_with_no_robot_connected_nothing_is_highlighted() -> None:
    """`palmpick serve --robot none`: an intent on the bus (a remote assist, a stale one) draws no halo and
    the status bar has no assist line: there is no arm and no scene for a fruit to be meant in."""
    from palmpick.config import load_config
    from palmpick.hmi.live import start_live
    from palmpick.hmi.server import ServeOptions
    from tests._wait import until

    live = start_live(load_config(), "none", "dragged", ServeOptions(port=0, camera_hz=0), None)
    try:
        ui = live.interface
        meant = AssistState("snap", 0.5, "intent", 1, (0.0, 0.35, 0.05), 0.9)
        live.loop.bus.publish("assist", 0, meant)
        assert until(lambda: ui.assist.loop_state is meant, 10)  # the page has drawn that state ...
        # ... and neither the 3D view, the assist group nor the status bar shows a fruit
        assert ui.assist.phase_md.content == "**Assist**: no robot connected"
        assert not ui.assist_highlight.visible and not ui.assist_highlight.halo.visible
        assert "NOT CONNECTED" in ui.status_md.content and "Assist" not in ui.status_md.content
    finally:
        live.close(park=False)
