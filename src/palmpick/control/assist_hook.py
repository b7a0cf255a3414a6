"""What the control loop asks of a picking assist (palmpick.assist implements it; control never imports it).

The loop calls the assist between the mapping (eq. 28) and the IK, and nowhere else: the assist changes the
target the IK and then the safety gate are given, never a joint command, so every step still goes through
`SafetyGate.step` with its limits, speeds and keep-outs (docs/assist.md).

- `shape(target_m, velocity_m_s, t_s)`: the hand's target (frame {0}, m) and its velocity -> the target
  to command (snap: blended toward the meant fruit; auto after a confirm: the approach to it);
- `confirm(t_s)`: the operator's double tap. "pick": start the pick now, as without an assist; "approach":
  the assist takes the approach and says when the arm is on the fruit (`arrived`); any other string: the
  tap is refused for that reason;
- `arrived(joints_deg, t_s)`: after "approach", True once the gripper is on the fruit: the loop then starts
  the pick under the gate's refusals, as for a tap;
- `cancel(reason)`: the e-stop, a lost hand, a mode change, a pick refused: the assist lets go at once;
- `pick_done(result, fruit_held)`: the pick sequence came back to rest: the next fruit's turn;
- `settings_changed()`: the operator set the mode or the level: publish the present state with them (a
  fruit meant stays meant in what the page shows).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

CONFIRM_PICK = "pick"
CONFIRM_APPROACH = "approach"


class TargetAssist(Protocol):
    def shape(self, target_m: np.ndarray, velocity_m_s: np.ndarray, t_s: float) -> np.ndarray: ...

    def confirm(self, t_s: float) -> str: ...

    def arrived(self, joints_deg: tuple[float, ...], t_s: float) -> bool: ...

    def cancel(self, reason: str) -> None: ...

    def pick_done(self, result: str, fruit_held: bool) -> None: ...

    def settings_changed(self) -> None: ...
