"""The oracle operator: aims with the exact inverse of eq. 28 at the true fruit, corrects by the exact error.

It knows every fruit's place in arm coordinates, so the targeting time it gives measures the loop (filter lag,
speed limit, settling), not a person: the reference the human-like operator (human.py) is compared with.

It reads the error only once the arm has settled (the gripper moving less than SETTLE_MM over SETTLE_S): read
while the arm still follows the hand through the filter, the error includes the way still to go, and a
correction by it overshoots, by more each time (the fault of the first version, which read it at the first
instant the joints were slower than 2 deg/s).
"""

from __future__ import annotations

import numpy as np

from palmpick.arm.kinematics import fk
from palmpick.hand.sources.synthetic.operator import SyntheticOperator
from palmpick.mission.inverse_mapping import palm_for_target
from palmpick.mission.station import Aim, OperatorIO, wait_still

AIM_TOL_M = 0.008  # taps once the gripper is this close to the fruit and settled
AIM_CORRECTIONS = 6
SETTLE_MM_S = 5.0  # settled: the gripper moves less than this (mm/s) over SETTLE_S
SETTLE_S = 0.3
SETTLE_TIMEOUT_S = 2.0
TAP_INTERVAL_S = 0.3


class OracleOperator:
    name = "oracle"
    attempts = 1

    def make_hand(self, seed: int, t0_us: int) -> SyntheticOperator:
        return SyntheticOperator(seed=seed, t0_us=t0_us)

    def aim(self, io: OperatorIO, fruit: int, hanging: int) -> Aim:
        mcfg = io.cfg.mapping
        # reach the fruit, then correct: move the hand by what the gripper still misses, mapped back into
        # the box (the mapping amplifies hand sway ~3x)
        io.play(io.hand.reach(palm_for_target(io.fruit_m(fruit), mcfg)))
        err = float("inf")
        for k in range(AIM_CORRECTIONS):
            wait_still(io, SETTLE_MM_S, SETTLE_S, SETTLE_TIMEOUT_S)
            target, grip = io.fruit_m(fruit), fk(io.cfg.arm, io.joints_deg())
            err = float(np.linalg.norm(target - grip))
            if err < AIM_TOL_M:
                return Aim(True, k, 1000.0 * err)
            delta = palm_for_target(target, mcfg) - palm_for_target(grip, mcfg)
            io.play(io.hand.reach(io.hand.position + delta))
        return Aim(True, AIM_CORRECTIONS, 1000.0 * err)  # it taps anyway, as the first version did

    def double_tap(self, io: OperatorIO) -> None:
        io.play(io.hand.tap(2, TAP_INTERVAL_S))
