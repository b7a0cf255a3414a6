"""The picking assist's controls: its mode (off / snap / auto) and its level 0-1, and what it makes of the
hand in words.

Both are the loop's settings (control/loop.py SETTINGS "assist", "assist_level"), changed through
LoopControl.set_setting like every other setting: a refusal is shown with its reason (the page's `call`)
and the control goes back to the loop's value. The loop publishes each change on "assist" (AssistState):
the controls follow that topic, so a change made elsewhere (another page, the config a session starts
from) shows here, and a change the page itself asked for comes back as the loop's own value.

`off` is the paper's behaviour; `snap` blends the target toward the fruit the palm heads for, by at most
the level; `auto` finishes the approach to a fruit the operator confirmed with the double tap. Neither
overrides the safety gate nor the stop (palmpick.assist).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from typing import Any

from palmpick.control.payloads import ASSIST_MODES, AssistState
from palmpick.hmi.status_bar import assist_line

LEVEL_STEP = 0.05
MODE_LABEL, LEVEL_LABEL = "Assist mode", "Assist level"
MODE_HINT = (
    "off: the paper's steering; snap: the target leans toward the fruit you head for; "
    "auto: after the double tap the arm finishes the approach"
)
LEVEL_HINT = "snap: the largest share of the target the fruit takes (0: none, 1: all of it)"


class AssistPanel:
    """Adds an "Assist" folder to gui's current container. `call(what, fn, *args)` is the page's request
    (shows "done" or "refused: reason", returns whether it was done); `set_setting` the loop's."""

    def __init__(
        self,
        gui: Any,
        start: AssistState,
        call: Callable[..., bool],
        set_setting: Callable[[str, object], None],
    ) -> None:
        self._call = call
        self._set_setting = set_setting
        self.loop_state = start  # the loop's mode and level as last published
        self._seen: AssistState | None = None  # the last event followed
        self._connected = True
        self._source: str | None = None
        # what this page asked for and the loop took, oldest first: the loop's state that comes back with
        # one of these is the echo of this page's own request, not a change made elsewhere (the page may
        # already have moved the control on: a slider stepped twice must not be set back to its first step)
        self._asked: deque[tuple[str, object]] = deque(maxlen=32)
        with gui.add_folder("Assist"):
            self.mode = gui.add_dropdown(MODE_LABEL, ASSIST_MODES, initial_value=start.mode, hint=MODE_HINT)
            self.level = gui.add_slider(LEVEL_LABEL, 0.0, 1.0, LEVEL_STEP, start.level, hint=LEVEL_HINT)
            self.phase_md = gui.add_markdown(assist_line(start))
        self.mode.on_update(lambda _: self._mode_changed())
        self.level.on_update(lambda _: self._level_changed())

    def _mode_changed(self) -> None:
        want = self.mode.value
        if want == self.loop_state.mode:
            return  # the page caught up with the loop: nothing to ask
        if self._call(f"assist = {want}", self._set_setting, "assist", want):
            self._asked.append(("mode", want))
        else:
            self.mode.value = self.loop_state.mode  # refused: show the loop's mode, not the click

    def _level_changed(self) -> None:
        want = float(self.level.value)
        if math.isclose(want, self.loop_state.level, abs_tol=1e-9):
            return
        if self._call(f"assist level = {want:.2f}", self._set_setting, "assist_level", want):
            self._asked.append(("level", want))
        else:
            self.level.value = self.loop_state.level

    def _echo(self, state: AssistState) -> bool:
        """Whether `state` is the loop's answer to one of this page's requests (dropping that request and
        the older ones: they are done). Each answer carries both values, the one asked and the other."""
        asked = self._asked
        for i in range(len(asked) - 1, -1, -1):
            key, value = asked[i]
            if value == (state.mode if key == "mode" else state.level):
                for _ in range(i + 1):
                    asked.popleft()
                return True
        return False

    def follow(self, state: AssistState | None, connected: bool = True, source: str | None = None) -> None:
        """Show the loop's assist (called by the page's refresh with the latest "assist" event); with no
        robot connected no fruit is meant, whatever the bus last said. `source`: why the assist has no
        fruit to mean on this robot (robot_view.py RobotView.assist_note), said while a mode is set."""
        if state is self._seen and connected == self._connected and source == self._source:
            return  # nothing new from the loop (the page refreshes on every topic's event)
        self._connected, self._source = connected, source
        text = assist_line(state, source) if connected else "**Assist**: no robot connected"
        if self.phase_md.content != text:
            self.phase_md.content = text
        if state is None or state is self._seen:
            return  # only the robot came or went
        self._seen = state
        self.loop_state = state
        if not self._echo(state):  # a change made elsewhere: show it
            if self.mode.value != state.mode:
                self.mode.value = state.mode
            if not math.isclose(float(self.level.value), state.level, abs_tol=1e-9):
                self.level.value = state.level
