"""palmpick bench loop: host processing per frame, frame in -> joint command out, without the robot.

The whole chain of the control loop runs per frame (steering hand, hand checks, filter chain, mapping,
IK with the four-step choice, safety gate with the keep-out check, trigger, events); the robot is a
stand-in that acknowledges at once, so only the host's work is timed. Frames come from the synthetic
operator (reaches, dwells and double taps across the interaction box) at 110 Hz. p50/p99 are wall time
per frame (what the contract asks); cpu_p50/p99 the thread's CPU time, which a busy host does not inflate.
"""

from __future__ import annotations

import time
from collections.abc import Iterable

import numpy as np

from palmpick.control.clock import SimClock
from palmpick.control.loop import ControlLoop
from palmpick.hand.frame import HandFrame
from palmpick.robots.base import Ack, Capabilities, RobotState


def vec3_4(q: Iterable[float]) -> tuple[float, float, float, float]:
    a, b, c, d = (float(x) for x in q)
    return (a, b, c, d)


WARMUP_FRAMES = 300  # the numba kernels compile on first use


class _Acknowledger:
    """Not a robot: it holds every command as reached and acknowledges at once (nothing to time)."""

    capabilities = Capabilities(can_pick=False, reports_fruit_held=False, name="bench stand-in")

    def __init__(self, q) -> None:
        self.q = vec3_4(q)
        self.n = 0

    def connect(self) -> RobotState:
        return self.state()

    def command_joints(self, joints_deg: tuple[float, float, float, float], speed_deg_s: float) -> Ack:
        self.q = vec3_4(joints_deg)
        self.n += 1
        return Ack(self.n, self.q)

    def state(self) -> RobotState:
        return RobotState(0.0, self.q)

    def start_pick(self, return_deg: tuple[float, float, float, float] | None = None) -> None:
        raise RuntimeError("the bench stand-in cannot pick")

    def stop(self) -> None:
        pass

    def reset_stop(self) -> None:
        pass

    def close(self) -> None:
        pass


def _frames(n: int, seed: int):
    from palmpick.hand.sources.synthetic import SyntheticOperator

    op = SyntheticOperator(seed=seed, t0_us=1_000_000)
    rng = np.random.default_rng(seed)
    out: list[HandFrame] = []
    while len(out) < n:
        target = (rng.uniform(-100, 100), rng.uniform(100, 300), rng.uniform(-60, 60))
        out += list(op.reach(target))
        out += list(op.dwell(0.3))
        out += list(op.tap(2, 0.3))
    return out[:n]


def run(config, frames: int = 20_000, seed: int = 1) -> dict:
    fr = _frames(frames + WARMUP_FRAMES, seed)
    clock = SimClock()
    robot = _Acknowledger(config.arm.zero_pose_deg)
    loop = ControlLoop(config, robot, clock)
    loop.start()
    loop.set_collaborative(True)
    # the stand-in reaches the ready pose at once; from then on the loop tracks the hand
    robot.q = vec3_4(loop.ready_deg)
    t0 = fr[0].timestamp_us
    times = np.empty(len(fr))
    cpu = np.empty(len(fr))
    for i, f in enumerate(fr):
        clock.advance_to((f.timestamp_us - t0) / 1e6)
        a, c = time.perf_counter_ns(), time.thread_time_ns()
        loop.on_frame(f)
        times[i] = (time.perf_counter_ns() - a) / 1e3
        cpu[i] = (time.thread_time_ns() - c) / 1e3
        if loop.modes.mode != "ready":
            loop.set_mode("ready")
    us = times[WARMUP_FRAMES:]
    cus = cpu[WARMUP_FRAMES:]
    return {
        "p50_us": round(float(np.percentile(us, 50)), 1),
        "p99_us": round(float(np.percentile(us, 99)), 1),
        "frames": int(us.size),
        "mean_us": round(float(us.mean()), 1),
        "max_us": round(float(us.max()), 1),
        # the thread's CPU time per frame: the same work without the time the OS gave other processes
        "cpu_p50_us": round(float(np.percentile(cus, 50)), 1),
        "cpu_p99_us": round(float(np.percentile(cus, 99)), 1),
        "commands": loop.stats.commands,
        "holds": loop.stats.holds,
        "limit_violations": loop.stats.limit_violations,
    }


def from_cli(config, args) -> dict:
    return run(config, frames=2_000 if getattr(args, "quick", False) else 20_000)
