"""What an operator model may use of the running mission (OperatorIO), what it answers (Aim), and the
watching of the arm until it looks still that every operator does between its movements."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from palmpick.config import RobotConfig
from palmpick.control.payloads import AssistState
from palmpick.hand.frame import HandFrame
from palmpick.hand.sources.synthetic.operator import SyntheticOperator


@dataclass
class OperatorIO:
    hand: SyntheticOperator
    play: Callable[[Iterator[HandFrame]], None]  # the loop takes these frames, the physics runs between
    now_s: Callable[[], float]
    fruit_m: Callable[[int], np.ndarray]  # the truth: for perception (or the oracle) only
    joints_deg: Callable[[], tuple[float, float, float, float]]
    joint_speeds_deg_s: Callable[[], np.ndarray]  # the truth as well: the oracle's "arm still"
    cfg: RobotConfig
    # what the page shows of the picking assist (the newest "assist" state): the highlighted fruit
    assist_state: Callable[[], AssistState | None] = lambda: None

    def dwell(self, seconds: float) -> None:
        self.play(self.hand.dwell(seconds))


@dataclass(frozen=True)
class Aim:
    on_target: bool  # the operator believes the gripper is on the fruit (it will tap)
    corrections: int  # submovements after the first reach
    believed_mm: float | None = None  # how far off the operator believed it was when it decided


def wait_still(
    io: OperatorIO, speed_mm_s: float, window_s: float, timeout_s: float, fruit: int | None = None
) -> bool:
    """Hold the hand still until the gripper (and the fruit, when given: a knocked fruit swings on its
    stalk) has moved less than speed_mm_s * window_s over the last window_s (True), or timeout_s passed
    (False). One frame at a time: the arm is watched as it runs."""
    from palmpick.arm.kinematics import fk

    arm = io.cfg.arm

    def where() -> np.ndarray:
        g = fk(arm, io.joints_deg())
        return g if fruit is None else np.concatenate([g, io.fruit_m(fruit)])

    t_end = io.now_s() + timeout_s
    seen: list[tuple[float, np.ndarray]] = [(io.now_s(), where())]
    step = io.hand.dt_s
    while True:
        io.dwell(step)
        now, here = io.now_s(), where()
        seen.append((now, here))
        while len(seen) > 2 and seen[1][0] <= now - window_s:
            seen.pop(0)
        if seen[0][0] <= now - window_s + 1e-9:
            moved = max(float(np.max(np.linalg.norm((here - p).reshape(-1, 3), axis=1))) for _, p in seen)
            if 1000.0 * moved < speed_mm_s * window_s:
                return True
        if now >= t_end:
            return False
