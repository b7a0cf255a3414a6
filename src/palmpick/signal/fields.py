"""Reading validated numbers out of a TOML table: every error names its field (e.g. `filter.beta`)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from palmpick.errors import ConfigError


def is_finite_vector(value: Any, n: int) -> bool:
    """A list or tuple of exactly n finite numbers (booleans are not numbers here)."""
    return (
        isinstance(value, list | tuple)
        and len(value) == n
        and all(isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) for x in value)
    )


def table(raw: Any, field: str) -> Mapping[str, Any]:
    if raw is None:
        return {}
    if not isinstance(raw, Mapping):
        raise ConfigError(field, f"must be a table, got {raw!r}")
    return raw


def reject_unknown(raw: Mapping[str, Any], known: set[str], field: str) -> None:
    unknown = set(raw) - known
    if unknown:
        raise ConfigError(field, f"unknown keys {sorted(unknown)} (known: {sorted(known)})")


def number(
    value: Any,
    field: str,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
) -> float:
    """A finite number within [lo, hi] (or (lo, hi] when lo_open)."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(field, f"must be a finite number, got {value!r}")
    v = float(value)
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ConfigError(field, f"must be {'>' if lo_open else '>='} {lo}, got {v}")
    if hi is not None and v > hi:
        raise ConfigError(field, f"must be <= {hi}, got {v}")
    return v


def integer(value: Any, field: str, *, lo: int | None = None, hi: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(field, f"must be an integer, got {value!r}")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise ConfigError(field, f"must be in {lo}..{hi}, got {value}")
    return value


def vector(value: Any, field: str, n: int = 3, *, positive: bool = False) -> tuple[float, ...]:
    if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != n:
        raise ConfigError(field, f"must be a list of {n} numbers, got {value!r}")
    out = tuple(
        number(v, f"{field}[{i}]", lo=0.0 if positive else None, lo_open=positive)
        for i, v in enumerate(value)
    )
    return out


def choice(value: Any, field: str, options: Sequence[str]) -> str:
    if value not in options:
        raise ConfigError(field, f"must be one of {list(options)}, got {value!r}")
    return value
