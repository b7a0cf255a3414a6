"""palmpick.fields: the one set of config value checks every section uses; every error names its field."""

from __future__ import annotations

import math

import pytest

from palmpick.errors import ConfigError
from palmpick.fields import (
    boolean,
    choice,
    integer,
    is_finite_number,
    is_finite_vector,
    is_integer,
    number,
    reject_unknown,
    required,
    table,
    vector,
)


def refused(call, *args, **kw) -> ConfigError:
    with pytest.raises(ConfigError) as exc:
        call(*args, **kw)
    return exc.value


@pytest.mark.parametrize("value", [True, False, "1", None, math.nan, math.inf, [1.0]])
def test_only_finite_non_boolean_numbers_are_numbers(value):
    assert not is_finite_number(value)
    assert refused(number, value, "s.k").field == "s.k"


def test_number_words_the_range_it_asks_for():
    assert number(3, "s.k", lo=0.0, hi=5.0) == 3.0 and isinstance(number(3, "s.k"), float)
    assert str(refused(number, 9.0, "s.k", lo=0.0, hi=5.0)) == "s.k: must be in [0.0, 5.0], got 9.0"
    assert str(refused(number, 0.0, "s.k", lo=0.0, lo_open=True)) == "s.k: must be > 0.0, got 0.0"
    assert str(refused(number, -1, "s.k", lo=0.0)) == "s.k: must be >= 0.0, got -1.0"
    assert str(refused(number, 7, "s.k", hi=5.0, unit="mm")) == "s.k: must be <= 5.0 mm, got 7.0"
    assert number(5.0, "s.k", lo=0.0, hi=5.0) == 5.0  # the bounds themselves are in


def test_integer_refuses_floats_and_booleans_and_words_its_unit():
    assert is_integer(3) and not is_integer(3.0) and not is_integer(True)
    assert integer(1500, "pick.p", lo=500, hi=2500, unit="us") == 1500
    assert str(refused(integer, 3000, "pick.p", lo=500, hi=2500, unit="us")) == (
        "pick.p: must be an integer in [500, 2500] us, got 3000"
    )
    assert str(refused(integer, 2, "f.w", lo=3)) == "f.w: must be an integer >= 3, got 2"
    assert refused(integer, True, "f.w").field == "f.w"


def test_vectors_name_the_bad_component():
    assert vector([1, 2, 3], "m.c") == (1.0, 2.0, 3.0)
    assert refused(vector, [1, math.nan, 3], "m.c").field == "m.c[1]"
    assert refused(vector, [1, 0, 3], "m.s", positive=True).field == "m.s[1]"
    assert refused(vector, "abc", "m.c").field == "m.c"
    assert is_finite_vector((1, 2.5), 2) and not is_finite_vector([1, True], 2)
    assert not is_finite_vector([1, 2, 3], 2) and not is_finite_vector({1: 2, 3: 4}, 2)


def test_tables_keys_booleans_and_choices():
    assert table(None, "t") == {} and table({"a": 1}, "t") == {"a": 1}
    assert refused(table, [1], "t").field == "t"
    reject_unknown({"a": 1}, {"a", "b"}, "t")
    assert "unknown keys ['z']" in str(refused(reject_unknown, {"z": 1}, {"a"}, "t"))
    assert required({"a": 0}, "a", "t") == 0
    assert str(refused(required, {}, "a", "t")) == "t.a: missing"
    assert boolean(False, "t.b") is False and refused(boolean, 1, "t.b").field == "t.b"
    assert choice("pose", "p.r", ("box_centre", "pose")) == "pose"
    assert refused(choice, "x", "p.r", ("box_centre", "pose")).field == "p.r"
    assert refused(choice, True, "a.sign", (1, -1)).field == "a.sign"  # True == 1 in Python
