"""fmcc's JSON is valid JSON always (fmcc/jsonout.py): a non-finite figure is
``null``, and the top-level object lists where (JSON Pointers), so a reader
can tell a missing figure from an infinite one. Python's own ``json.dumps``
writes ``NaN`` and ``Infinity``, which a strict parser refuses."""

from __future__ import annotations

import json
import math

from hypothesis import given, settings
from hypothesis import strategies as st

from fmcc import jsonout


def _strict(text: str):
    def refuse(constant):
        raise ValueError(f"not JSON: {constant}")
    return json.loads(text, parse_constant=refuse)


def test_a_non_finite_figure_is_null_and_flagged():
    figures = {"worst error: grasp": math.inf, "bad steps": 0, "x": [1.0, math.nan, -math.inf],
               "nested/key~": {"a": math.nan}}
    with_python = json.dumps(figures)
    try:
        _strict(with_python)
        raise AssertionError("json.dumps wrote valid JSON for non-finite numbers")
    except ValueError:
        pass
    read = _strict(jsonout.dumps(figures))
    assert read["worst error: grasp"] is None and read["x"] == [1.0, None, None] and read["bad steps"] == 0
    assert read["nested/key~"] == {"a": None}
    assert read[jsonout.NONFINITE] == ["/worst error: grasp", "/x/1", "/x/2", "/nested~1key~0/a"]


def test_finite_values_are_written_as_before():
    figures = {"a": 1.5, "b": [1, 2, {"c": -0.0}], "d": "text", "e": None, "f": True}
    assert jsonout.dumps(figures, indent=2) == json.dumps(figures, indent=2)


_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=True, allow_infinity=True) | st.text(),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=5), children, max_size=4),
    max_leaves=20)


@settings(max_examples=200, deadline=None)
@given(_values)
def test_any_value_gives_valid_json_and_flags_exactly_the_non_finite(value):
    text = jsonout.dumps(value)
    read = _strict(text)
    flagged = read.get(jsonout.NONFINITE, []) if isinstance(read, dict) and isinstance(value, dict) else []

    def count(v):
        if isinstance(v, float):
            return int(not math.isfinite(v))
        if isinstance(v, dict):
            return sum(count(x) for x in v.values())
        if isinstance(v, list):
            return sum(count(x) for x in v)
        return 0
    if isinstance(value, dict):
        assert len(flagged) == count(value)
