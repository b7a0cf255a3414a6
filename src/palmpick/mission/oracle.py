"""The oracle operator: aims with the exact inverse of eq. 28 at the true fruit, corrects by the exact error.

It knows every fruit's place in arm coordinates, so the targeting time it gives measures the loop (filter lag,
speed limit, settling), not a person: the reference the human-like operator (human.py) is compared with.

It reads the error once the joints turn slower than 2 deg/s. That instant can come while the arm still
follows the hand through the filter, and the hand's sway (the "recorded" profile, up to 6.5 mm sd, ~3x at
the gripper through eq. 28) moves the arm by more than its 8 mm tolerance: its corrections then chase both
and may grow (measured: waiting for a settled gripper instead made it slower, not closer; see
docs/operator-model.md). That rule is kept; only its tap changed: after six corrections it reads the
error once more and taps within 15 mm, else corrects on, and it never taps on a fruit it could not reach.
"""

from __future__ import annotations

import numpy as np

from palmpick.arm.kinematics import fk
from palmpick.hand.sources.synthetic.operator import SyntheticOperator
from palmpick.mission.inverse_mapping import palm_for_target
from palmpick.mission.station import Aim, OperatorIO

AIM_TOL_M = 0.008  # taps once the gripper is this close to the fruit and settled
AIM_CORRECTIONS = 6
# after AIM_CORRECTIONS it reads the error once more and taps within this (the jaws close on a fruit up to
# ~20 mm off their centre), and corrects on (up to MAX_CORRECTIONS) while farther: the first version tapped
# right after its 6th correction, unread, and closed on air (seed 1, 6 fruit)
TAP_MAX_M = 0.015
MAX_CORRECTIONS = 18
STILL_DEG_S = 2.0  # "the arm is still": every joint slower than this
STILL_TIMEOUT_S = 2.0
STILL_STEP_S = 0.05
TAP_INTERVAL_S = 0.3


class OracleOperator:
    name = "oracle"
    attempts = 1

    def __init__(self) -> None:
        self.errors: list[list[float]] = []  # per aim: the error (mm) read before each correction

    def make_hand(self, seed: int, t0_us: int) -> SyntheticOperator:
        return SyntheticOperator(seed=seed, t0_us=t0_us)

    def aim(self, io: OperatorIO, fruit: int, hanging: int) -> Aim:
        mcfg = io.cfg.mapping
        # reach the fruit, then correct: move the hand by what the gripper still misses, mapped back into
        # the box (the mapping amplifies hand sway ~3x)
        io.play(io.hand.reach(palm_for_target(io.fruit_m(fruit), mcfg)))
        err = float("inf")
        seen: list[float] = []
        self.errors.append(seen)
        for k in range(MAX_CORRECTIONS):
            self._wait_still(io)
            target, grip = io.fruit_m(fruit), fk(io.cfg.arm, io.joints_deg())
            err = float(np.linalg.norm(target - grip))
            seen.append(1000.0 * err)
            if err < AIM_TOL_M or (k >= AIM_CORRECTIONS and err < TAP_MAX_M):
                return Aim(True, k, 1000.0 * err)
            delta = palm_for_target(target, mcfg) - palm_for_target(grip, mcfg)
            io.play(io.hand.reach(io.hand.position + delta))
        return Aim(False, MAX_CORRECTIONS, 1000.0 * err)  # no tap on a fruit it cannot reach

    @staticmethod
    def _wait_still(io: OperatorIO) -> None:
        t_end = io.now_s() + STILL_TIMEOUT_S
        while float(np.max(np.abs(io.joint_speeds_deg_s()))) >= STILL_DEG_S and io.now_s() < t_end:
            io.dwell(STILL_STEP_S)

    def double_tap(self, io: OperatorIO) -> None:
        io.play(io.hand.tap(2, TAP_INTERVAL_S))
