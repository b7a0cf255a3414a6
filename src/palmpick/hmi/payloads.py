"""The EventBus payloads the interface draws, read once into typed values (control/events.py's TOPICS).

A payload arrives as the dict the loop published (or as a remote robot sent it: docs/remote.md, `state`),
so each reader here checks its shape in one place and gives a dataclass, or None when the payload is
missing or is not what the topic carries; the page then draws from typed fields, never from a dict.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

Joints4 = tuple[float, float, float, float]
Vec3 = tuple[float, float, float]


def _numbers(value: Any, n: int) -> tuple[float, ...] | None:
    if not isinstance(value, list | tuple) or len(value) != n:
        return None
    if not all(isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) for x in value):
        return None
    return tuple(float(x) for x in value)


@dataclass(frozen=True)
class Joints:
    """`joints/state` or `joints/command`: the D-H angles theta1..theta4 (deg, eq. 1)."""

    joints_deg: Joints4

    @classmethod
    def read(cls, payload: dict[str, Any] | None) -> Joints | None:
        q = _numbers((payload or {}).get("joints_deg"), 4)
        return None if q is None else cls((q[0], q[1], q[2], q[3]))


@dataclass(frozen=True)
class Target:
    """`target`: frame {4}'s origin in frame {0} (m), and whether the IK found joints for it."""

    target_m: Vec3
    reachable: bool

    @classmethod
    def read(cls, payload: dict[str, Any] | None) -> Target | None:
        t = _numbers((payload or {}).get("target_m"), 3)
        if t is None:
            return None
        return cls((t[0], t[1], t[2]), bool((payload or {}).get("reachable", True)))


@dataclass(frozen=True)
class PickDone:
    """`pick` with result "done": the fruit the sequence took (None when the robot cannot tell which)."""

    fruit: str | None

    @classmethod
    def read(cls, payload: dict[str, Any] | None) -> PickDone | None:
        p = payload or {}
        if p.get("result") != "done":
            return None
        fruit = p.get("fruit")
        return cls(fruit if isinstance(fruit, str) else None)


def collaborative(mode: dict[str, Any] | None) -> bool | None:
    """`mode`'s collaborative switch, or None when the payload does not say."""
    value = (mode or {}).get("collaborative")
    return None if value is None else bool(value)
