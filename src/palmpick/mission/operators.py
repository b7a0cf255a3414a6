"""The operator models the synthetic mission runs, behind one small interface.

An operator makes the hand (a seeded SyntheticOperator), aims the arm at a fruit with it and confirms with a
double tap; the mission around it (mission/harvest.py) chooses the fruit, watches the loop's picks and
keeps the score. What an operator may use of the running mission is OperatorIO: its hand, the frames it
plays, the clock, and the scene (fruit and joints) which only its perception may read.

- "human" (human.py): sees through the interface's views with a person's errors, moves in noisy
  minimum-jerk submovements, corrects after a reaction time; the default.
- "oracle" (oracle.py): aims with the exact inverse of eq. 28 at the true fruit and corrects by the exact
  error: it measures the loop, not a person.
"""

from __future__ import annotations

from typing import Protocol

from palmpick.config import RobotConfig
from palmpick.hand.sources.synthetic.operator import SyntheticOperator
from palmpick.mission.station import Aim, OperatorIO

OPERATORS = ("human", "oracle")


class Operator(Protocol):
    name: str
    attempts: int  # picks of one fruit before the operator leaves it

    def make_hand(self, seed: int, t0_us: int) -> SyntheticOperator: ...

    def aim(self, io: OperatorIO, fruit: int, hanging: int) -> Aim: ...

    def double_tap(self, io: OperatorIO) -> None: ...


def make_operator(name: str, seed: int, cfg: RobotConfig) -> Operator:
    """The named operator model, seeded (a bad name is a clear ValueError)."""
    if name == "human":
        from palmpick.mission.human import HumanOperator

        return HumanOperator(seed, cfg.arm)
    if name == "oracle":
        from palmpick.mission.oracle import OracleOperator

        return OracleOperator()
    raise ValueError(f"unknown operator {name!r} (known: {', '.join(OPERATORS)})")
