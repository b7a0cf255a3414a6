"""The settings window's keep-out boxes: every box the safety gate checks, listed, drawn, and changed here.

A box of the operator's own can be added, moved, resized and removed. The robot config's boxes (the
pedestal, the basket, ...) are the builder's: they change only after "Unlock the config's boxes" is ticked,
and only for this session (the config file stays as it is; every change is a "mode" setting event in the
recording). The loop's gate refuses a box the arm stands in, and every refusal changes nothing.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from palmpick.fields import vec3
from palmpick.hmi import scene3d

RED = (220, 30, 30)
NEW = "(new box)"
Box = tuple[tuple[float, float, float], tuple[float, float, float]]


def _fmt(v) -> str:
    return "(" + ", ".join(f"{float(x):.3f}" for x in v) + ")"


def parse_corner(text: str) -> list[float]:
    """'x y z' or 'x, y, z' in metres; ValueError otherwise (the gate checks the numbers themselves)."""
    values = [float(v) for v in text.replace(",", " ").split()]
    if len(values) != 3:
        raise ValueError(f"a corner is 3 numbers 'x y z' in metres, got {text!r}")
    return values


class KeepOutPanel:
    def __init__(
        self,
        gui: Any,  # viser's GUI and scene handles (viser is read without types: pyproject.toml)
        scene: Any,
        config_boxes: tuple[tuple[str, Any, Any], ...],
        call: Callable[..., bool],
        set_setting: Callable[[str, Any], None],
        say: Callable[[str], None],
    ) -> None:
        self._scene, self._call, self._set, self._say = scene, call, set_setting, say
        self.config_names = {n for n, _, _ in config_boxes}
        self.boxes: dict[str, Box] = {n: (tuple(lo), tuple(hi)) for n, lo, hi in config_boxes}
        self.nodes: dict[str, Any] = {}
        self.list_md = gui.add_markdown("")
        self.show = gui.add_checkbox("Show keep-out boxes", True)
        self.show.on_update(lambda _: self._visible(bool(self.show.value)))
        self.choice = gui.add_dropdown("Keep-out box", (NEW, *self.boxes), initial_value=NEW)
        self.choice.on_update(lambda _: self._chosen())
        # in frame {0}, metres: the loop's safety gate checks every box from the moment it is applied
        self.name = gui.add_text("Box name", "my-box")
        self.min = gui.add_text("Box min x y z (m)", "0.30 0.30 0.30")
        self.max = gui.add_text("Box max x y z (m)", "0.40 0.40 0.40")
        self.unlock = gui.add_checkbox(
            "Unlock the config's boxes", False, hint="change the robot config's boxes for this session only"
        )
        gui.add_button("Add / update box").on_click(lambda _: self.apply())
        gui.add_button("Remove box").on_click(lambda _: self.remove())
        for name, box in self.boxes.items():
            self._draw(name, box)
        self._relist()

    # -- what the operator does ----------------------------------------------------------------------
    def apply(self) -> bool:
        name = self.name.value.strip()
        try:
            lo, hi = parse_corner(self.min.value), parse_corner(self.max.value)
        except ValueError as exc:
            self._say(f"refused: keep-out box {name}: {exc}")
            return False
        box = {"name": name, "min_m": lo, "max_m": hi}
        if name in self.boxes:
            box["config_boxes"] = bool(self.unlock.value)
            ok = self._call(f"keep-out box {name} moved", self._set, "keepout_replace", box)
        else:
            ok = self._call(f"keep-out box {name}", self._set, "keepout_add", box)
        if ok:
            self.boxes[name] = (vec3(lo), vec3(hi))
            self._draw(name, self.boxes[name])
            self._relist(choose=name)
        return ok

    def remove(self) -> bool:
        name = self.choice.value
        if name == NEW or name not in self.boxes:
            self._say("refused: choose the keep-out box to remove")
            return False
        ok = self._call(
            f"removed keep-out box {name}",
            self._set,
            "keepout_remove",
            {"name": name, "config_boxes": bool(self.unlock.value)},
        )
        if ok:
            del self.boxes[name]
            self.nodes.pop(name).remove()
            self._relist(choose=NEW)
        return ok

    # -- the page --------------------------------------------------------------------------------------
    def _chosen(self) -> None:
        box = self.boxes.get(self.choice.value)
        if box is not None:
            self.name.value = self.choice.value
            self.min.value, self.max.value = (" ".join(f"{x:.3f}" for x in c) for c in box)

    def _draw(self, name: str, box: Box) -> None:
        old = self.nodes.pop(name, None)
        if old is not None:
            old.remove()
        lo, hi = box
        self.nodes[name] = self._scene.add_line_segments(
            f"/keepout/{name}",
            scene3d.box_segments(vec3(np.add(lo, hi) / 2), vec3(np.subtract(hi, lo))),
            RED,
            thickness=0.002,
            visible=bool(self.show.value),
        )

    def _relist(self, choose: str | None = None) -> None:
        lines = [
            f"- {n}{' (config)' if n in self.config_names else ''}: {_fmt(lo)} → {_fmt(hi)} m"
            for n, (lo, hi) in self.boxes.items()
        ]
        self.list_md.content = "**Keep-out boxes** (checked by the safety gate)\n\n" + (
            "\n".join(lines) or "none"
        )
        self.choice.options = (NEW, *self.boxes)
        if choose is not None:
            self.choice.value = choose

    def _visible(self, on: bool) -> None:
        for node in self.nodes.values():
            node.visible = on
