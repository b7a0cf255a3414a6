"""The headless demo: the synthetic operator picks every fruit of a seeded tree with the simulated robot.

The operator (palmpick.hand.sources.synthetic.SyntheticOperator) makes the frames; this module is the
person's intent around it, as in the paper's operational test (section 3, Table 4): switch collaboration
on, wait for the arm at the ready point, reach the next fruit (nearest first) through the interaction box,
watch the arm settle on it, double-tap, wait for the robot's "operation finished", go on. The robot, the
loop, the filters, the mapping and the trigger are the real ones; only the hand is synthetic.

Times come from the simulated clock; the physics runs only as fast as the host steps it.
"""

from __future__ import annotations

import contextlib
import logging
import math
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from palmpick.arm.kinematics import fk
from palmpick.config import RobotConfig
from palmpick.control.events import EventBus
from palmpick.control.loop import LoopMode
from palmpick.hand.frame import HandFrame
from palmpick.mapping import MappingConfig
from palmpick.robots.sim.drive import DriveStats, take_frame
from palmpick.robots.sim.robot import SimRobot
from palmpick.robots.sim.scene import make_scene
from palmpick.session import build_session

log = logging.getLogger(__name__)

T0_US = 1_000_000  # the synthetic operator's first timestamp
SETTLE_S = 0.5  # the tree settles before the operator starts
AIM_TOL_M = 0.008  # the operator taps once the gripper is this close to the fruit and still
AIM_CORRECTIONS = 6
TAP_TRIES = 3
PICK_TIMEOUT_S = 30.0


def palm_for_target(target_m, cfg: MappingConfig) -> np.ndarray:
    """Where the operator puts the palm to point the arm at target_m: eq. (28) read backwards (the
    normalised form, the configured box). The person does this by eye; the model does it exactly."""
    x, y, z = (float(v) for v in target_m)
    theta = math.degrees(math.atan2(y, x))
    r = math.hypot(x, y)
    c = np.asarray(cfg.box_center_mm, dtype=float)
    half = np.asarray(cfg.box_size_mm, dtype=float) / 2
    lo, hi = c - half, c + half
    u = np.array(
        [
            1.0 - (cfg.theta_end_deg - theta) / (cfg.theta_end_deg - cfg.theta_start_deg),
            1.0 - (cfg.z_top_m - z) / (cfg.z_top_m - cfg.z_bottom_m),
            (cfg.r_far_m - r) / (cfg.r_far_m - cfg.r_near_m),
        ]
    )
    return lo + np.clip(u, 0.0, 1.0) * (hi - lo)


@dataclass
class FruitResult:
    name: str
    targeting_s: float | None = None
    double_tap_ms: float | None = None
    response_ms: float | None = None
    picked: bool = False
    in_basket: bool = False
    tries: int = 0
    note: str | None = None

    def as_json(self) -> dict[str, Any]:
        ok = self.picked
        return {
            "fruit": self.name,
            "targeting_s": round(self.targeting_s, 3) if ok and self.targeting_s is not None else None,
            "double_tap_ms": round(self.double_tap_ms, 1) if ok and self.double_tap_ms is not None else None,
            "response_ms": round(self.response_ms, 3) if ok and self.response_ms is not None else None,
            "picked": ok,
            "in_basket": self.in_basket,
            "note": self.note,
        }


@dataclass
class MissionReport:
    fruits: int
    per_fruit: list[FruitResult] = field(default_factory=list)
    sim_seconds: float = 0.0
    wall_seconds: float = 0.0
    limit_violations: int = 0
    violations: dict[str, int] = field(default_factory=dict)
    frames: int = 0
    dropped_waiting: int = 0
    parked: bool = False
    robot: str = ""
    hand: str = ""

    def as_json(self) -> dict[str, Any]:
        return {
            "fruits": self.fruits,
            "picked": sum(f.picked for f in self.per_fruit),
            "in_basket": sum(f.in_basket for f in self.per_fruit),
            "limit_violations": self.limit_violations,
            "sim_seconds": round(self.sim_seconds, 3),
            "wall_seconds": round(self.wall_seconds, 3),
            "per_fruit": [f.as_json() for f in self.per_fruit],
            "violations": self.violations,
            "frames": self.frames,
            "parked": self.parked,
            "robot": self.robot,
            "hand": self.hand,
        }


class Mission:
    def __init__(
        self,
        cfg: RobotConfig,
        n_fruits: int,
        seed: int,
        loop_mode: LoopMode = "stream",
        bus: EventBus | None = None,
        on_frame: Callable[[HandFrame], None] | None = None,
        realtime: bool = False,
        lock: threading.RLock | None = None,
    ) -> None:
        from palmpick.hand.sources.synthetic import SyntheticOperator

        self.cfg = cfg
        self.scene = make_scene(cfg, n_fruits, seed)
        self.sim = SimRobot(cfg, self.scene)
        # the session on the simulator's clock, as every command builds it; waiting is the mission's own
        self.session = build_session(cfg, self.sim, bus=bus, loop_mode=loop_mode, wait=self._wait)
        self.loop = self.session.loop
        self.op = SyntheticOperator(seed=seed, t0_us=T0_US)
        self.stats = DriveStats()
        self.on_frame = on_frame
        self.realtime = realtime  # pace the frames on the wall clock (someone is watching)
        self.lock = lock if lock is not None else contextlib.nullcontext()
        self._t0 = T0_US - int(SETTLE_S * 1e6)  # device time of sim time 0
        self._wall0: float | None = None

    def _wait(self, dt: float) -> None:
        """The loop waits (parking): the physics runs on; a watched run also lets the wall clock pass."""
        self.sim.advance_to(self.sim.clock.now_s() + dt)
        if self.realtime:
            time.sleep(dt)

    def _pump(self, frames: Iterator[HandFrame]) -> None:
        for f in frames:
            if self.realtime:
                if self._wall0 is None:
                    self._wall0 = time.monotonic() - self.sim.clock.now_s()
                lag = (f.timestamp_us - self._t0) / 1e6 - (time.monotonic() - self._wall0)
                if lag > 0:
                    time.sleep(lag)
            with self.lock:
                take_frame(self.loop, self.sim, f, self._t0, self.stats)
            if self.on_frame is not None:
                self.on_frame(f)

    def _dwell_until(self, done: Callable[[], bool], timeout_s: float, step_s: float = 0.05) -> bool:
        t_end = self.sim.clock.now_s() + timeout_s
        while not done():
            if self.sim.clock.now_s() >= t_end:
                return False
            self._pump(self.op.dwell(step_s))
        return True

    def _gripper_m(self) -> np.ndarray:
        return fk(self.cfg.arm, self.sim.joints_deg())

    def _arm_still(self) -> bool:
        return bool(np.max(np.abs(np.degrees(self.sim.data.qvel[self.sim._jv]))) < 2.0)

    def run(self) -> MissionReport:
        wall0 = time.perf_counter()
        self.sim.advance_to(SETTLE_S)
        self.loop.start()
        self.loop.set_collaborative(True)  # "Switch On" (Fig. 11): picking ready mode
        report = MissionReport(
            fruits=len(self.scene.fruits), robot=self.sim.capabilities.name, hand="synthetic"
        )
        self._dwell_until(lambda: self.loop.tracking, 15.0)
        left = list(range(len(self.scene.fruits)))
        results = {i: FruitResult(self.scene.fruits[i].name) for i in left}
        while left:
            here = self._gripper_m()
            pos = self.sim.fruit_positions()
            i = min(left, key=lambda k: float(np.linalg.norm(pos[k] - here)))  # nearest first
            left.remove(i)
            self._pick_one(i, results[i])
        # not under the lock: the page's emergency stop must get through while the arm parks (the gate and
        # the robot both refuse to move once stopped)
        report.parked = self.loop.park()
        inside = self.sim.in_basket()
        for i, r in results.items():
            r.in_basket = bool(inside[i])
        report.per_fruit = [results[i] for i in range(len(self.scene.fruits))]
        report.sim_seconds = self.sim.clock.now_s()
        report.wall_seconds = time.perf_counter() - wall0
        report.violations = dict(self.sim.violations, commands=self.loop.stats.limit_violations)
        report.limit_violations = sum(report.violations.values())
        report.frames = self.stats.frames
        report.dropped_waiting = self.stats.dropped_waiting
        return report

    def _pick_one(self, i: int, res: FruitResult) -> None:
        mcfg = self.cfg.mapping
        # reach the fruit, then correct by eye: move the hand by what the gripper still misses, mapped back
        # into the box (a person watching the arm does this; the mapping amplifies hand sway ~3x)
        self._pump(self.op.reach(palm_for_target(self.sim.fruit_positions()[i], mcfg)))
        for _ in range(AIM_CORRECTIONS):
            self._dwell_until(self._arm_still, 2.0)
            fruit, grip = self.sim.fruit_positions()[i], self._gripper_m()
            if np.linalg.norm(fruit - grip) < AIM_TOL_M:
                break
            delta = palm_for_target(fruit, mcfg) - palm_for_target(grip, mcfg)
            self._pump(self.op.reach(self.op.position + delta))
        n_before = len(self.loop.picks)
        accepted = None
        for _ in range(TAP_TRIES):
            res.tries += 1
            self._pump(self.op.tap(2, 0.3))
            self._dwell_until(lambda n=n_before: len(self.loop.picks) > n, 0.4)  # type: ignore[misc]
            recs = self.loop.picks[n_before:]
            accepted = next((r for r in recs if r.accepted), None)
            if accepted is not None:
                break
            if recs:
                res.note = f"refused: {recs[-1].refusal}"
            n_before = len(self.loop.picks)
            self._pump(self.op.dwell(0.5))
        if accepted is None:
            res.note = res.note or "no double tap recognised"
            return
        done = self._dwell_until(lambda: accepted.done_s is not None and self.loop.tracking, PICK_TIMEOUT_S)
        res.targeting_s = accepted.targeting_s
        res.double_tap_ms = accepted.double_tap_ms
        res.response_ms = accepted.response_ms
        res.picked = bool(done and accepted.result == "done" and accepted.fruit_held)
        if not res.picked:
            res.note = f"pick {accepted.result or 'unfinished'}, fruit held: {accepted.fruit_held}"


def run_headless(cfg: RobotConfig, fruits: int, seed: int, loop_mode: LoopMode = "stream") -> MissionReport:
    return Mission(cfg, fruits, seed, loop_mode=loop_mode).run()
