"""The Robot protocol (robots/base.py) checked for real: isinstance() on a runtime-checkable Protocol looks at
the method names only, so a backend whose command_joints took other parameters would still pass it."""

from __future__ import annotations

import inspect

from palmpick.robots.base import Robot


def assert_is_a_robot(obj) -> None:
    """Every public method of the Robot protocol, on obj, with its parameters by name and in order."""
    checked = 0
    for name, member in inspect.getmembers(Robot, inspect.isfunction):
        if name.startswith("_"):
            continue
        want = list(inspect.signature(member).parameters)[1:]
        got = getattr(obj, name, None)
        assert callable(got), f"{type(obj).__name__} has no method {name}"
        assert list(inspect.signature(got).parameters) == want, (name, want)
        checked += 1
    assert checked >= 5, f"the Robot protocol lists only {checked} methods: this check read the wrong class"
