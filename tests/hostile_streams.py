"""Hostile but mostly valid input streams for the safety property tests, and the tally of whether they moved.

A stream is a list of segments, most of them motion inside the interaction box (reaches, holds, jumps between
the box's corners); between them the hand is lost and comes back, goes unsure or out of the box, the
coordinates turn NaN or infinite, the device clock stalls or steps back, frames come twice or swapped, and
the host falls silent for a while. A property that holds on such a stream only means something if the
stream moved the arm, so each test counts the steps that could move it and those that did (MoveTally).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from hypothesis import strategies as st

BOX_CENTRE = np.array([0.0, 200.0, 0.0])
BOX_HALF = np.array([235.247, 235.247, 147.751]) / 2
FRAME_S = 1 / 110  # the Leap's frame period

# a point in the box as fractions of its half-size, -1..1 on each axis (a bit inside the faces)
inside = st.tuples(*[st.floats(-0.97, 0.97)] * 3)
corner = st.tuples(*[st.sampled_from([-0.97, 0.97])] * 3)

# (kind, parameters): the weights of st.one_of come from repetition, valid motion far more often
segment = st.one_of(
    st.tuples(st.just("reach"), inside, st.integers(3, 40)),  # a smooth reach over n frames
    st.tuples(st.just("reach"), inside, st.integers(3, 40)),
    st.tuples(st.just("reach"), inside, st.integers(3, 40)),
    st.tuples(st.just("jump"), corner, st.integers(3, 30)),  # straight to a corner, held n frames
    st.tuples(st.just("jump"), corner, st.integers(3, 30)),
    st.tuples(st.just("hold"), st.none(), st.integers(2, 20)),  # the hand still
    st.tuples(st.just("lost"), st.none(), st.integers(1, 40)),  # no hand, then it comes back
    st.tuples(st.just("nan"), st.sampled_from([math.nan, math.inf, -math.inf]), st.integers(1, 6)),
    st.tuples(st.just("unsure"), st.floats(0.0, 0.15), st.integers(1, 6)),  # confidence below the minimum
    st.tuples(st.just("outside"), st.tuples(*[st.floats(1.6, 3.0)] * 3), st.integers(1, 6)),
    st.tuples(st.just("stall"), st.none(), st.integers(1, 4)),  # device clock stops, the host's runs
    st.tuples(st.just("back"), st.floats(0.001, 0.2), st.integers(1, 3)),  # device clock steps back
    st.tuples(st.just("duplicate"), st.none(), st.integers(1, 3)),  # the same frame again, no time passes
    st.tuples(st.just("swap"), st.none(), st.just(2)),  # two frames in the wrong order
    st.tuples(st.just("gap"), st.floats(0.05, 1.5), st.just(1)),  # the host hears nothing for a while
)
streams = st.lists(segment, min_size=4, max_size=14)


@dataclass
class Frame:
    """One input: host time (s, always forward), device stamp (s, may stall or go back), the palm (Leap mm)
    or None for no hand, its confidence."""

    host_s: float
    device_s: float
    palm: tuple[float, float, float] | None
    confidence: float


def expand(segments, start_frac=(0.0, 0.0, 0.0)) -> list[Frame]:
    """The frames of a stream of segments, starting with the palm at start_frac of the box."""
    out: list[Frame] = []
    host = dev = 0.0
    here = BOX_CENTRE + np.asarray(start_frac) * BOX_HALF

    def emit(palm, conf=1.0, dhost=FRAME_S, ddev=None):
        nonlocal host, dev
        host += dhost
        dev += dhost if ddev is None else ddev
        out.append(Frame(host, dev, None if palm is None else tuple(float(v) for v in palm), conf))

    for kind, arg, n in segments:
        if kind == "reach":
            goal = BOX_CENTRE + np.asarray(arg) * BOX_HALF
            for k in range(1, n + 1):
                emit(here + (goal - here) * k / n)
            here = goal
        elif kind == "jump":
            here = BOX_CENTRE + np.asarray(arg) * BOX_HALF
            for _ in range(n):
                emit(here)
        elif kind == "hold":
            for _ in range(n):
                emit(here)
        elif kind == "lost":
            for _ in range(n):
                emit(None)
        elif kind == "nan":
            for k in range(n):
                p = here.copy()
                p[k % 3] = arg
                emit(p)
        elif kind == "unsure":
            for _ in range(n):
                emit(here, conf=arg)
        elif kind == "outside":
            p = BOX_CENTRE + np.asarray(arg) * BOX_HALF
            for _ in range(n):
                emit(p)
        elif kind == "stall":
            for _ in range(n):
                emit(here, ddev=0.0)
        elif kind == "back":
            emit(here, ddev=-arg)
            for _ in range(n - 1):
                emit(here)
        elif kind == "duplicate" and out:
            last = out[-1]
            for _ in range(n):
                out.append(Frame(last.host_s, last.device_s, last.palm, last.confidence))
        elif kind == "swap":
            a, b = here, here + np.array([3.0, -2.0, 1.0])
            emit(b, ddev=2 * FRAME_S)  # the later frame first
            emit(a, ddev=-FRAME_S)
        elif kind == "gap":
            emit(here, dhost=arg)
    return out


@dataclass
class MoveTally:
    """Steps that could move the arm and those that did, over all the streams of one test."""

    steps: int = 0
    eligible: int = 0
    moved: int = 0

    def add(self, could_move: bool, moved: bool) -> None:
        self.steps += 1
        if could_move:
            self.eligible += 1
            self.moved += bool(moved)

    @property
    def fraction(self) -> float:
        return self.moved / self.eligible if self.eligible else 0.0

    def report(self, record_property, name: str) -> str:
        text = (
            f"{name}: {self.moved} of {self.eligible} steps that could move the arm moved it "
            f"({100 * self.fraction:.1f} %), {self.steps} steps in all"
        )
        record_property(f"{name}_steps", self.steps)
        record_property(f"{name}_could_move", self.eligible)
        record_property(f"{name}_moved", self.moved)
        record_property(f"{name}_moved_fraction", round(self.fraction, 4))
        print(text)
        return text
