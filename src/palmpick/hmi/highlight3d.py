"""The meant fruit in the 3D view: a translucent, outlined halo around the assist's `fruit_m`
(control/payloads.py AssistState) with a label naming the fruit and the intent's confidence.

Yellow while the fruit is only meant (phase intent), cyan once confirmed (auto: the arm finishes the
approach): the same colours as the ring in the camera's picture (hmi/camera_overlay.py). Nothing is drawn at
idle or after a cancel, nor when no robot is connected (the fruit of a robot that is gone is not there).
The nodes are made once and shown, moved or hidden: each change is one small message to every browser.
"""

from __future__ import annotations

from typing import Any

from palmpick.control.payloads import AssistState
from palmpick.hmi.camera_overlay import CONFIRMED_RGB, MEANT_RGB

HALO_OPACITY = 0.45  # the fruit stays visible through it
# larger than the camera's ring: the 3D view sees the tree from over a metre away, where 40 mm round a
# 30 mm fruit is a thin rim; the outline (a wireframe sphere) reads at a glance against the leaves
HALO_RADIUS_M = 0.05
LABEL_LIFT_M = 0.01  # the label this far above the halo


def label_text(state: AssistState) -> str:
    """What the halo's label says: which fruit, and how sure the assist is (or that it is confirmed)."""
    name = f"fruit {state.fruit}" if state.fruit is not None else "fruit"
    if state.phase == "confirmed":
        return f"{name}: confirmed"
    return f"{name} meant ({100.0 * state.confidence:.0f} %)"


class FruitHighlight:
    """`show(state)`: the halo and label of an intent or confirmed state; hidden for anything else."""

    def __init__(self, scene: Any, root: str = "/assist") -> None:
        self.halo = scene.add_icosphere(
            f"{root}/halo",
            radius=HALO_RADIUS_M,
            color=MEANT_RGB,
            opacity=HALO_OPACITY,
            subdivisions=2,
            cast_shadow=False,
            receive_shadow=False,
            visible=False,
        )
        self.outline = scene.add_icosphere(
            f"{root}/halo/outline",  # a child of the halo: moved and hidden with it
            radius=HALO_RADIUS_M * 1.02,
            color=MEANT_RGB,
            subdivisions=1,
            wireframe=True,
            cast_shadow=False,
            receive_shadow=False,
        )
        self.label = scene.add_label(f"{root}/label", "", anchor="bottom-center", visible=False)
        self.shown: tuple | None = None  # (phase, position, text) drawn now; None: hidden

    def show(self, state: AssistState | None) -> None:
        if state is None or state.phase not in ("intent", "confirmed") or state.fruit_m is None:
            if self.shown is not None:
                self.halo.visible = False
                self.label.visible = False
                self.shown = None
            return
        at = tuple(float(x) for x in state.fruit_m)
        text = label_text(state)
        want = (state.phase, at, text)
        if want == self.shown:
            return
        old = self.shown
        if old is None or old[0] != state.phase:
            rgb = CONFIRMED_RGB if state.phase == "confirmed" else MEANT_RGB
            self.halo.color = rgb
            self.outline.color = rgb
        if old is None or old[1] != at:
            self.halo.position = at
            self.label.position = (at[0], at[1], at[2] + HALO_RADIUS_M + LABEL_LIFT_M)
        if old is None or old[2] != text:
            self.label.text = text
        if old is None:
            self.halo.visible = True
            self.label.visible = True
        self.shown = want

    @property
    def visible(self) -> bool:
        return self.shown is not None
