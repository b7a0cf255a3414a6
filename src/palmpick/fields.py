"""Validated values of a robot config (TOML): every error is a ConfigError that names its field.

One module for every section ([arm], [mapping], [filter], [trigger], [safety], [pick], [remote]), so a
value is checked, and its error worded, the same way wherever it sits: `safety.hand_margin_mm: must be in
[0.0, 500.0], got 900.0`. `is_integer`, `is_finite_number` and `is_finite_vector` are the bare tests, for
readers that raise their own error (the remote messages' MessageError). The Leap wire-frame parser (hand/parse.py) keeps
its own checks: they carry per-reason counters and a fast path for ~40 vectors a frame.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, TypeGuard, TypeVar, cast

from palmpick.errors import ConfigError

T = TypeVar("T")


def is_finite_number(value: object) -> TypeGuard[int | float]:
    """An int or float that is finite (booleans are not numbers here, though Python counts them as ints)."""
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def is_integer(value: object) -> TypeGuard[int]:
    """An int that is not a boolean (a float 3.0 is not an integer here: a count or id is written whole)."""
    return isinstance(value, int) and not isinstance(value, bool)


def is_finite_vector(value: object, n: int) -> TypeGuard[Sequence[float]]:
    """A list or tuple of exactly n finite numbers."""
    return isinstance(value, list | tuple) and len(value) == n and all(is_finite_number(x) for x in value)


def table(raw: object, field: str) -> Mapping[str, Any]:
    """A TOML table; an absent one (None) is empty, so every key takes its default."""
    if raw is None:
        return {}
    if not isinstance(raw, Mapping):
        raise ConfigError(field, f"must be a table, got {raw!r}")
    return raw


def reject_unknown(raw: Mapping[str, Any], known: Iterable[str], field: str) -> None:
    """Every section's check for keys it does not know: a misspelt key would silently keep its default
    (`ofset_deg = 10` leaving the offset at 0 drives a real servo wrong). The error names the section and
    the key, and the closest known key: `arm.joints[0]: unknown keys ['ofset_deg'] (did you mean
    offset_deg?)`. A new section calls this with its own known keys, e.g. set(cls.__dataclass_fields__).
    """
    known = set(known)
    unknown = sorted(str(k) for k in set(raw) - known)
    if not unknown:
        return
    import difflib  # here: only a bad config pays for the hints (reading a good one is every start-up)

    hints = []
    for key in unknown:
        close = difflib.get_close_matches(key, sorted(known), n=1, cutoff=0.6)
        if close:
            hints.append(f"{close[0]}?" if len(unknown) == 1 else f"{close[0]} for {key}?")
    hint = f"did you mean {', '.join(hints)}" if hints else f"known: {', '.join(sorted(known))}"
    raise ConfigError(field, f"unknown keys {unknown} ({hint})")


def required(raw: Mapping[str, Any], key: str, field: str) -> Any:  # a TOML value, checked by the caller
    if key not in raw:
        raise ConfigError(f"{field}.{key}", "missing")
    return raw[key]


def _range(lo: float | None, hi: float | None, lo_open: bool, unit: str) -> str:
    unit = f" {unit}" if unit else ""
    if lo is not None and hi is not None:
        return f"in {'(' if lo_open else '['}{lo}, {hi}]{unit}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {lo}{unit}"
    return f"<= {hi}{unit}"


def number(
    value: object,
    field: str,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    unit: str = "",
) -> float:
    """A finite number within [lo, hi] (or (lo, hi] when lo_open); `unit` only words the error."""
    if not is_finite_number(value):
        raise ConfigError(field, f"must be a finite number, got {value!r}")
    v = float(value)
    if (lo is not None and (v < lo or (lo_open and v == lo))) or (hi is not None and v > hi):
        raise ConfigError(field, f"must be {_range(lo, hi, lo_open, unit)}, got {v}")
    return v


def integer(
    value: object, field: str, *, lo: int | None = None, hi: int | None = None, unit: str = ""
) -> int:
    if not is_integer(value):
        raise ConfigError(field, f"must be an integer, got {value!r}")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise ConfigError(field, f"must be an integer {_range(lo, hi, False, unit)}, got {value}")
    return value


def boolean(value: object, field: str) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(field, f"must be true or false, got {value!r}")
    return value


def vector(value: object, field: str, n: int = 3, *, positive: bool = False) -> tuple[float, ...]:
    if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != n:
        raise ConfigError(field, f"must be a list of {n} numbers, got {value!r}")
    return tuple(
        number(v, f"{field}[{i}]", lo=0.0 if positive else None, lo_open=positive)
        for i, v in enumerate(value)
    )


def vec3(values: Iterable[float | str]) -> tuple[float, float, float]:
    """Three numbers as a float triple (a position, a size); ValueError if there are not exactly three."""
    x, y, z = (float(v) for v in values)
    return (x, y, z)


def choice(value: object, field: str, options: Sequence[T]) -> T:
    # `True in (1, -1)` holds in Python: a boolean is never one of the options
    if isinstance(value, bool) or value not in options:
        raise ConfigError(field, f"must be one of {list(options)}, got {value!r}")
    return cast(T, value)  # equal to one of `options`
