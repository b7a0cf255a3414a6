"""The settings window's keep-out boxes: added, moved and removed from the page, the robot config's only
after an explicit unlock and for the session only, all enforced by the loop's gate."""

from __future__ import annotations

import pytest

from palmpick.config import load_config
from palmpick.hmi.live import start_live
from palmpick.hmi.server import ServeOptions


@pytest.fixture
def live():
    session = start_live(load_config(), "sim", "dragged", ServeOptions(port=0, camera_hz=0), None, fruits=1)
    yield session
    session.close(park=False)


def _gate_boxes(live) -> dict:
    return {b.name: (b.min_m, b.max_m) for b in live.loop.safety.cfg.keepout}


def test_page_adds_moves_and_removes_a_box_of_its_own(live) -> None:
    panel, ui = live.interface.keepout, live.interface
    before = _gate_boxes(live)
    assert set(before) == {"pedestal", "basket"} and set(panel.boxes) == set(before)
    assert "pedestal (config)" in panel.list_md.content and set(panel.nodes) == set(before)

    panel.name.value, panel.min.value, panel.max.value = "post", "0.30 0.30 0.30", "0.35, 0.40, 0.45"
    assert panel.apply(), ui.action_md.content
    assert ui.action_md.content == "done: keep-out box post"
    assert _gate_boxes(live)["post"] == ((0.30, 0.30, 0.30), (0.35, 0.40, 0.45))
    assert panel.choice.value == "post" and "post" in panel.choice.options and "post" in panel.nodes

    # move it: the same name replaces the box in the gate
    panel.max.value = "0.38 0.42 0.50"
    assert panel.apply(), ui.action_md.content
    assert _gate_boxes(live)["post"] == ((0.30, 0.30, 0.30), (0.38, 0.42, 0.50))

    # malformed corners and an inverted box are refused on the page and change nothing
    for lo, hi in (
        ("0.2 0.2 zero", "0.3 0.3 0.3"),
        ("0.2 0.2", "0.3 0.3 0.3"),
        ("0.5 0.5 0.5", "0.2 0.2 0.2"),
    ):
        panel.name.value, panel.min.value, panel.max.value = "bad", lo, hi
        assert not panel.apply()
        assert ui.action_md.content.startswith("refused: "), (lo, hi, ui.action_md.content)
        assert "bad" not in _gate_boxes(live) and "bad" not in panel.boxes

    panel.choice.value = "post"
    assert panel.remove(), ui.action_md.content
    assert _gate_boxes(live) == before and "post" not in panel.nodes and panel.choice.value == "(new box)"


def test_the_config_boxes_change_only_when_unlocked(live) -> None:
    panel, ui = live.interface.keepout, live.interface
    before = _gate_boxes(live)
    panel.choice.value = "basket"
    panel._chosen()  # what the dropdown's update does: the fields show the chosen box
    assert (panel.name.value, panel.min.value) == ("basket", "0.175 -0.070 -0.400")
    panel.max.value = "0.45 0.20 -0.20"
    assert not panel.apply() and "unlock them first" in ui.action_md.content
    assert not panel.remove() and "unlock them first" in ui.action_md.content
    assert _gate_boxes(live) == before

    panel.unlock.value = True
    assert panel.apply(), ui.action_md.content
    assert _gate_boxes(live)["basket"] == ((0.175, -0.07, -0.40), (0.45, 0.20, -0.20))
    # the config file itself is untouched: a fresh load still has the builder's basket
    fresh = {b.name: b.max_m for b in load_config().safety.keepout}
    assert fresh["basket"] == (0.415, 0.17, -0.24)
    panel.choice.value = "pedestal"
    assert panel.remove(), ui.action_md.content
    assert set(_gate_boxes(live)) == {"basket"} and "pedestal" not in panel.nodes


def test_a_box_the_arm_stands_in_is_refused(live) -> None:
    """The arm at zero stands straight up over the base: a box around its tool would trap it."""
    panel, ui = live.interface.keepout, live.interface
    from palmpick.arm.kinematics import frame_origins

    tool = frame_origins(live.loop.arm, live.robot.state().joints_deg)[-1]
    panel.name.value = "trap"
    panel.min.value = " ".join(f"{x - 0.05:.3f}" for x in tool)
    panel.max.value = " ".join(f"{x + 0.05:.3f}" for x in tool)
    assert not panel.apply()
    assert "inside the box 'trap'" in ui.action_md.content and "trap" not in _gate_boxes(live)
