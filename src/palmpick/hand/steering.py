"""Which hand steers when the frame has several: one rule for replay, the live loop, the operator's station
and the plots (a recording's steering palm), so each shows the hand the arm follows.

The Leap reports every hand in view, each with its side (protocol v6) or without (v1); the robot config's
`[hand] steering_side` names the side that steers (docs/architecture.md, "The data path").
"""

from __future__ import annotations

from typing import Literal

from palmpick.hand.config import SIDES
from palmpick.hand.frame import Hand, HandFrame

Rule = Literal["only", "side", "x_order", "none"]


def steering_hand(frame: HandFrame, side: str = "right") -> tuple[Hand | None, Rule]:
    """The hand that steers, and the rule that chose it (shown in the output).

    - one hand in view: it steers, whatever its side ("only");
    - several: the one of the configured side ("side");
    - several and no side sent (protocol v1): the one farthest toward that side along x ("x_order"): the
      Leap's +x is the operator's right.
    """
    if side not in SIDES:
        raise ValueError(f"side must be one of {SIDES}")
    if not frame.hands:
        return None, "none"
    if len(frame.hands) == 1:
        return frame.hands[0], "only"
    h = frame.hand(side)  # type: ignore[arg-type]
    if h is not None:
        return h, "side"
    if all(x.side is None for x in frame.hands):
        pick = max if side == "right" else min
        return pick(frame.hands, key=lambda x: x.palm_position[0]), "x_order"
    return None, "none"  # two hands, both of the other side: no steering hand
