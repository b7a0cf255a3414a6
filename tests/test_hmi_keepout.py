"""The settings window's keep-out boxes: added and removed from the page, enforced by the loop's gate."""

from __future__ import annotations

from palmpick.config import load_config
from palmpick.hmi.live import start_live
from palmpick.hmi.server import ServeOptions


def test_page_adds_and_removes_a_keepout_box() -> None:
    cfg = load_config()
    live = start_live(cfg, "sim", "dragged", ServeOptions(port=0), None, fruits=1)
    try:
        ui = live.interface
        names = lambda: [b.name for b in live.loop.safety.cfg.keepout]  # noqa: E731
        before = names()
        ui.box_name.value = "post"
        ui.box_min.value = "0.30 0.30 0.30"
        ui.box_max.value = "0.35, 0.40, 0.45"
        ui._add_keepout()
        assert ui.action_md.content == "✔ keep-out box post", ui.action_md.content
        assert names() == [*before, "post"]
        assert live.loop.safety.cfg.box("post").max_m == (0.35, 0.40, 0.45)
        assert [n for n, _ in ui.added_boxes] == ["post"]
        # a malformed box is refused on the page and changes nothing
        ui.box_name.value = "bad"
        ui.box_max.value = "0.2 0.2 zero"
        ui._add_keepout()
        assert ui.action_md.content.startswith("⚠️ refused") and names() == [*before, "post"]
        ui.box_max.value = "0.2 0.2 0.2"  # max below min
        ui._add_keepout()
        assert ui.action_md.content.startswith("⚠️ refused") and names() == [*before, "post"]
        ui._remove_keepout()
        assert names() == before and ui.added_boxes == []
        ui._remove_keepout()  # nothing added here any more: the config's boxes stay
        assert ui.action_md.content.startswith("⚠️ refused") and names() == before
    finally:
        live.close(park=False)
