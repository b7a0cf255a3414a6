"""Driving the loop on the simulator's clock: frames at their own time stamps, the physics in between.

A frame stamped t (device us) is taken when the simulated clock reaches t - t0. In stop-and-wait mode
(the paper's timer, Fig. 11) a frame that arrives before the previous command's acknowledgement is
dropped, as the paper's host did with its timer switched off.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from palmpick.control.loop import ControlLoop
from palmpick.hand.frame import HandFrame
from palmpick.robots.sim.robot import SimRobot


@dataclass
class DriveStats:
    frames: int = 0
    taken: int = 0
    dropped_waiting: int = 0


def take_frame(loop: ControlLoop, sim: SimRobot, frame: HandFrame, t0_us: int, stats: DriveStats) -> bool:
    """Advance the physics to the frame's time and give it to the loop; False if stop-and-wait dropped it."""
    stats.frames += 1
    t = (frame.timestamp_us - t0_us) / 1e6
    if t > sim.clock.now_s():
        sim.advance_to(t)
    if loop.loop_mode == "stop_and_wait" and t < loop.busy_until_s:
        stats.dropped_waiting += 1
        return False
    loop.on_frame(frame)
    stats.taken += 1
    return True


def drive(loop: ControlLoop, sim: SimRobot, frames: Iterable[HandFrame], t0_us: int) -> DriveStats:
    stats = DriveStats()
    for f in frames:
        take_frame(loop, sim, f, t0_us, stats)
    return stats
