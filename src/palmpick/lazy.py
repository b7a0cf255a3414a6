"""Names a package imports on first use (PEP 562), so that reading one light module of it loads no more.

    __getattr__, __dir__ = lazy_names(__name__, globals(), {"FruitPerception": "perceive", ...})

A command that only reads the robot config's [perception] or [assist] section (`palmpick ik`) then does not
load the detector, the tracker or the assist; the first `from palmpick.perception import FruitPerception`
imports perception/perceive.py and keeps the name, so later look-ups are plain attributes.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any


def lazy_names(
    package: str, namespace: dict[str, Any], where: Mapping[str, str]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """A package's __getattr__ and __dir__ for `where` (name -> the submodule that defines it)."""

    def __getattr__(name: str) -> Any:
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{package}.{module}"), name)
        namespace[name] = value  # once: the next look-up is a plain attribute
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(where))

    return __getattr__, __dir__
